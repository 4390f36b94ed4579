#!/usr/bin/env bash
# The main job on an embedded default (no data download): install what is missing, build the
# library and the two programs, simulate a short HDL-64E-like sequence of a street with moving
# cars and pedestrians (raw sweeps, motion-distorted as KITTI's), and run frame-to-frame
# odometry on it (deskewed, as wgicp_odometry does for raw sweeps) with our registration weighted by
# the shipped model (models/wgicp_default.wgnn, 25 % of the points rejected),
# pcl::GeneralizedIterativeClosestPoint and our registration without weights, side by side.
# Outputs (poses, per-frame CSV, trajectory.png) land in build/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
source scripts/generator.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target wgicp_simulate wgicp_odometry
frames=${FRAMES:-40}
trajectory=()
if [ -f ../shared/data/kitti_odometry_poses/00.txt ]; then
  trajectory=(-trajectory ../shared/data/kitti_odometry_poses/00.txt)
fi
build/examples/wgicp_simulate -out build/demo/sequence -frames "$frames" -seed 1 "${trajectory[@]}"
build/examples/wgicp_odometry build/demo/sequence -voxel 0.5 -compare \
  -model wgicp_default.wgnn -rejection 0.25 -out build/demo/odometry
