#!/usr/bin/env bash
# Reproduces every figure of docs/RESULTS.md with the shipped default model
# (models/wgicp_default.wgnn) and writes the generated tables into it (between the
# "<!-- generated: ... -->" markers, scripts/fill_results.py). Needs ../shared/data (or
# $PCL_WGICP_DATA_DIR); about 25 minutes on the development machine (2 cores). Extra
# arguments go to wgicp_evaluate (e.g. -model my.wgnn). Run it on a quiet machine: the
# frame times are part of the results.
#   docs/results/validation/   wgicp_evaluate on the validation frames [44, 55): where the
#                              motion prior's weight and the adaptive threshold were chosen
#   docs/results/kd1/          held-out test frames [55, 77) (deskewed) and unseen simulated
#                              drives, hard correspondences (k_d = 1, the default)
#   docs/results/kd3/          the same with soft correspondences (k_d = 3, training's)
#   docs/results/kd1_raw/      the real test frames not deskewed (what deskewing gives)
#   docs/results/traffic/      simulated dense traffic with exact poses (scripts/traffic.sh)
#   docs/results/accuracy_time/  error against frame time (scripts/accuracy_time.sh)
#   docs/results/rings/        the ground rings' pull towards zero motion (scripts/rings.py)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${PCL_WGICP_DATA_DIR:-../shared/data}
export PCL_WGICP_DATA_DIR="$DATA"
bash scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target wgicp_evaluate wgicp_odometry wgicp_simulate
E=build/examples/wgicp_evaluate
common=(-data "$DATA" -threads 2 -priors 0.001,0.01 -thresholds 0.4,0.45,0.5 "$@")
"$E" "${common[@]}" -out docs/results/validation -kd 1 -split validation
for kd in 1 3; do
  "$E" "${common[@]}" -out "docs/results/kd$kd" -kd "$kd"
done
"$E" "${common[@]}" -out docs/results/kd1_raw -kd 1 -deskew off
bash scripts/traffic.sh "$DATA"
bash scripts/accuracy_time.sh "$DATA"
/usr/bin/python3 scripts/rings.py "$DATA" docs/results/rings
/usr/bin/python3 scripts/fill_results.py docs/RESULTS.md
