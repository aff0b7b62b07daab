# Programs the VM tier (tests/vm/run.sh) runs inside the guest against real
# kernel drivers. Built natively with everything else, never run by ctest on
# the host (they need vivid / dummy_hcd, which only the VM has).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(Threads REQUIRED)

add_executable(vm_usb_loopback usb_loopback.c ${CMAKE_SOURCE_DIR}/hil/usb_gadget.c)
target_include_directories(vm_usb_loopback PRIVATE ${CMAKE_SOURCE_DIR}/hil ${CMAKE_SOURCE_DIR}/protocol)
target_link_libraries(vm_usb_loopback PRIVATE PkgConfig::LIBUSB Threads::Threads)

add_executable(vm_v4l2_vivid v4l2_vivid.c)
target_link_libraries(vm_v4l2_vivid PRIVATE ogm_host)

# Attaches ogm-sim's USB/IP camera (--usbip) to vhci_hcd (tests/vm/uvc.sh).
add_executable(vm_usbip_attach usbip_attach.c)
# Exposure changes through V4L2 + uvcvideo against ogm-sim's truth file.
add_executable(vm_uvc_exposure uvc_exposure.c)
target_link_libraries(vm_uvc_exposure PRIVATE ogm_host)
