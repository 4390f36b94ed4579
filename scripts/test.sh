#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs every test.
# Real-data tests read ../shared/data (or $PCL_WGICP_DATA_DIR) and skip when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh "$@"
ctest --test-dir build --output-on-failure -j"$(nproc)"
