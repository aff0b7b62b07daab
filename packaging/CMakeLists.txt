# Install rules and the Debian package (CPack's DEB generator).
#
# `cmake --install BUILD [--prefix P]` puts ogm and ogm-sim into bin/, the
# man pages into share/man/man1, the bash completion where bash-completion
# looks (share/bash-completion/completions/ogm), and the docs into
# share/doc/ogm. `cpack -G DEB` in the build tree makes ogm_VERSION_ARCH.deb
# whose Depends are computed by dpkg-shlibdeps from the binaries' own
# libraries, so they are the Debian packages actually linked.
include(GNUInstallDirs)

install(TARGETS ogm ogm-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Man pages from the programs' own --help (packaging/man.sh, help2man), so
# the two cannot drift: ogm(1), ogm-COMMAND(1) for every command, ogm-sim(1).
find_program(HELP2MAN help2man REQUIRED)
set(man_dir ${CMAKE_BINARY_DIR}/man)
add_custom_command(OUTPUT ${man_dir}/ogm.1
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${man_dir}
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/man.sh $<TARGET_FILE:ogm>
          $<TARGET_FILE:ogm-sim> ${man_dir}
  DEPENDS ogm ogm-sim man.sh VERBATIM)
add_custom_target(man ALL DEPENDS ${man_dir}/ogm.1)
install(DIRECTORY ${man_dir}/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/ogm.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME ogm)
install(FILES ${CMAKE_SOURCE_DIR}/README.md ${CMAKE_SOURCE_DIR}/LICENSE
        DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}
        FILES_MATCHING PATTERN "*.md")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ogm)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "OGM rig software developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "control and processing software for the OGM goniometric reflectance rig")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# ogm links Aravis, so dpkg-shlibdeps lists it; ogm-sim dlopen()s the same.
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "bash-completion")
# Data, not a linked library: ogm report copies Chart.js into each report.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libjs-chart.js")
include(CPack)
