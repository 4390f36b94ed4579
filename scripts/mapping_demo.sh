#!/usr/bin/env bash
# A simulated loop mapped in one command (no data needed):
#
#   bash scripts/mapping_demo.sh [output folder, default /tmp/pcl_wgicp_mapping_demo]
#
# Simulates 220 frames of a street laid around a circle of 60 m radius (one lap is 189
# frames at 2 m per frame, so the last 30 frames revisit the start), then runs
# wgicp_mapping on it: scan-to-map odometry, loop closure, the global map and map.png.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/pcl_wgicp_mapping_demo}
BIN=build/examples
if [ ! -x "$BIN/wgicp_mapping" ] || [ ! -x "$BIN/wgicp_simulate" ]; then
  bash scripts/install_deps.sh
  bash scripts/build.sh
fi
mkdir -p "$OUT"
# The ego path, KITTI pose format in lidar coordinates: counter-clockwise around the
# circle, 2 m per frame, heading along it.
awk 'BEGIN { r = 60; for (i = 0; i < 220; i++) { a = i * 2 / r;
  printf "%.9f %.9f 0 %.9f %.9f %.9f 0 %.9f 0 0 1 0\n",
         cos(a), -sin(a), r * sin(a), sin(a), cos(a), r * (1 - cos(a)) } }' \
  > "$OUT/circle.txt"
"$BIN/wgicp_simulate" -out "$OUT/sequence" -frames 220 -trajectory "$OUT/circle.txt" \
  -lidar_frame -azimuth_step 0.5 -seed 7
"$BIN/wgicp_mapping" "$OUT/sequence" -out "$OUT/map"
