#!/usr/bin/env bash
# Trains the default weight model (models/wgicp_default.wgnn) as documented in
# models/MODEL_CARD.md: real scans [0, 44) of ../shared/data/kitti_raw_0005_even (deskewed), four
# simulated drives and two in dense traffic, hard rejection 0/25/50 % drawn per pair, validation on
# real [44, 55) and two simulated drives (one in traffic), early stopping, at most 45 minutes on
# this project's 2-core machine (20 minutes for the shipped model). Writes the model and its per-epoch log next to it.
# OUT=<file> writes the model elsewhere; extra arguments go to wgicp_train (e.g. -epochs 3).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target wgicp_train
out=${OUT:-models/wgicp_default.wgnn}
build/examples/wgicp_train -ratios 0,0.25,0.5 "$@" -out "$out" -log "${out%.wgnn}_training.csv" -threads 2
