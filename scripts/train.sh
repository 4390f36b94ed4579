#!/usr/bin/env bash
# Trains the default weight model (models/wgicp_default.wgnn) as documented in
# models/MODEL_CARD.md: real scans [0, 44) of ../shared/data/kitti_raw_0005_even and four simulated
# drives, validation on real [44, 55) and one simulated drive, early stopping, at most 45 minutes
# on this project's 2-core machine. Writes the model and its per-epoch log next to it.
# OUT=<file> writes the model elsewhere; extra arguments go to wgicp_train (e.g. -epochs 3).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target wgicp_train
out=${OUT:-models/wgicp_default.wgnn}
build/examples/wgicp_train "$@" -out "$out" -log "${out%.wgnn}_training.csv" -threads 2
