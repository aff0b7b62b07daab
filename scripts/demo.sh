#!/usr/bin/env bash
# The main job: build everything and run the simulated rig's demo
# (`ogm demo`: starts ogm-sim, measures a simulated red silk-like sample with
# the default plan, separates it into the four components and writes a
# report). Installs the Debian packages it needs first.
#   scripts/demo.sh [ogm demo options, see build/bin/ogm demo --help]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh build
cmake --preset native >/dev/null
cmake --build --preset native -j "$(nproc)"
exec build/bin/ogm demo "$@"
