#!/usr/bin/env bash
# Builds the Debian packages of pcl_wgicp into build/package/ with CPack:
#   pcl-wgicp_<version>_<arch>.deb      library, programs, models, documentation
#   pcl-wgicp-dev_<version>_<arch>.deb  headers, CMake package, pkg-config file
# Uses (and, if needed, configures and builds) ./build; extra arguments go to the configure step.
# Install with: sudo apt-get install ./build/package/pcl-wgicp_*.deb
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build/CMakeCache.txt ] || [ $# -gt 0 ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@"
fi
cmake --build build -j"$(nproc)" --target pcl_wgicp $(
  for f in examples/*.cpp; do basename "$f" .cpp; done)
rm -rf build/package
mkdir -p build/package
(cd build && cpack -G DEB -B "$(pwd)/package" > package/cpack.log 2>&1) || {
  cat build/package/cpack.log >&2
  echo "package.sh: cpack failed (log above)" >&2
  exit 1
}
rm -rf build/package/_CPack_Packages
ls -1 build/package/*.deb
