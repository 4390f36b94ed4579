#!/usr/bin/env bash
# Configures and builds pcl_wgicp into ./build (Release). Extra CMake options pass through,
# e.g. scripts/build.sh -DPCL_WGICP_WERROR=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/generator.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build build -j"$(nproc)"
