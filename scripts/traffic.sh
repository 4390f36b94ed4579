#!/usr/bin/env bash
# Dense traffic with exact ground truth (docs/RESULTS.md, "Traffic"): three simulated
# drives (KITTI trajectories 05, 07, 08 as in the held-out simulated set, unseen seeds
# 401-403, frames 100-139, sweep distortion as in raw KITTI scans) with 8 vehicles moving
# alongside the ego car 2-3 m away, and the same drives without them. On each:
# frame-to-frame odometry (deskewed, 0.5 m voxels, constant-velocity guess) with our
# registration plain, with the shipped model at 25 and 50 % rejection and with adaptive
# rejection (weights below 0.45), and pcl::GeneralizedIterativeClosestPoint. Writes
# docs/results/traffic/{summary.md,per_frame.csv} through scripts/traffic.py.
#   bash scripts/traffic.sh [data folder]      (about 5 minutes)
# MODEL=<file|name> weights with another model (default wgicp_default.wgnn), OUT=<folder>
# writes elsewhere (default docs/results/traffic); scripts/compare_models.py compares the
# per_frame.csv of two such runs pair by pair.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${1:-${PCL_WGICP_DATA_DIR:-../shared/data}}
POSES="$DATA/kitti_odometry_poses"
[ -d "$POSES" ] || { echo "traffic.sh: no $POSES (give the data folder)" >&2; exit 1; }
BIN=build/examples
for p in wgicp_simulate wgicp_odometry; do
  [ -x "$BIN/$p" ] || cmake --build build -j"$(nproc)" --target "$p"
done
OUT=${OUT:-docs/results/traffic}
MODEL=${MODEL:-wgicp_default.wgnn}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"
drives=("401 05.txt 100" "402 07.txt 100" "403 08.txt 100")
for d in "${drives[@]}"; do
  read -r seed trajectory start <<< "$d"
  for traffic in 0 8; do
    seq="$WORK/sim${seed}_traffic${traffic}"
    echo "seed $seed ($trajectory), traffic $traffic" >&2
    "$BIN/wgicp_simulate" -out "$seq" -frames 40 -trajectory "$POSES/$trajectory" \
      -start "$start" -seed "$seed" -sweep 0.1 -traffic "$traffic" > /dev/null 2>&1
    common=("$seq/velodyne" -voxel 0.5 -threads 2 -deskew on -model "$MODEL")
    "$BIN/wgicp_odometry" "${common[@]}" -rejection 0.25 -compare -out "$seq/r25" > /dev/null 2>&1
    "$BIN/wgicp_odometry" "${common[@]}" -rejection 0.5 -out "$seq/r50" > /dev/null 2>&1
    "$BIN/wgicp_odometry" "${common[@]}" -rejection_threshold 0.45 -out "$seq/adaptive" \
      > /dev/null 2>&1
  done
done
/usr/bin/python3 scripts/traffic.py "$WORK" "$OUT"
