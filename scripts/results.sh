#!/usr/bin/env bash
# Reproduces docs/RESULTS.md: builds wgicp_evaluate and runs it with the shipped default model on
# the held-out data (real frames [55, 77) of ../shared/data/kitti_raw_0005_even and simulated
# drives with unseen seeds) twice: with hard correspondences (k_d = 1, the registration's default,
# docs/results/kd1/) and with the soft correspondences the model was trained with (k_d = 3,
# docs/results/kd3/); each folder gets summary.md, summary.csv, per_frame.csv and
# error_vs_rejection.svg. Extra arguments go to wgicp_evaluate (e.g. -model my.wgnn -seeds 5).
# Timings depend on the machine and its load: run it on a quiet machine.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target wgicp_evaluate
for kd in 1 3; do
  build/examples/wgicp_evaluate "$@" -out "docs/results/kd$kd" -kd "$kd" -threads 2
done
