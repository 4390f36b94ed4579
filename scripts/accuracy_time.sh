#!/usr/bin/env bash
# Accuracy per millisecond on the real drive (docs/RESULTS.md, "Accuracy per
# millisecond"): frame-to-frame odometry on the held-out test frames [55, 77) of
# ../shared/data/kitti_raw_0005_even (21 pairs, reference poses) over voxel sizes 0.2-1.0 m,
# raw and deskewed, for our registration (plain, and the shipped model at 25 and 50 %
# rejection) and pcl::GeneralizedIterativeClosestPoint, each with the constant-velocity
# guess. Writes docs/results/accuracy_time/{runs.csv,accuracy_time.svg} through
# scripts/accuracy_time.py. Times are per frame (loading excluded), 2 threads: run it on
# a quiet machine. About 10 minutes on the development machine.
#   bash scripts/accuracy_time.sh [data folder]
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${1:-${PCL_WGICP_DATA_DIR:-../shared/data}}
RAW="$DATA/kitti_raw_0005_even/pcd"
[ -d "$RAW" ] || { echo "accuracy_time.sh: no $RAW (give the data folder)" >&2; exit 1; }
BIN=build/examples
[ -x "$BIN/wgicp_odometry" ] || cmake --build build -j"$(nproc)" --target wgicp_odometry
OUT=docs/results/accuracy_time
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"
common=(-first 55 -max_frames 22 -frame_period 0.2 -threads 2)
for deskew in off on; do
  for voxel in 0.2 0.25 0.35 0.5 0.75 1.0; do
    run="$WORK/${deskew}_${voxel}"
    echo "voxel $voxel m, deskew $deskew" >&2
    # Plain, pcl::GICP and the model at 25 % in one run (-compare); 50 % alone.
    "$BIN/wgicp_odometry" "$RAW" "${common[@]}" -voxel "$voxel" -deskew "$deskew" \
      -model wgicp_default.wgnn -rejection 0.25 -compare -out "$run/r25" > /dev/null
    "$BIN/wgicp_odometry" "$RAW" "${common[@]}" -voxel "$voxel" -deskew "$deskew" \
      -model wgicp_default.wgnn -rejection 0.5 -out "$run/r50" > /dev/null
  done
done
/usr/bin/python3 scripts/accuracy_time.py "$WORK" "$OUT"
