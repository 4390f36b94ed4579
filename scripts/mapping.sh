#!/usr/bin/env bash
# The mapping evaluation of docs/MAPPING.md (not CI: about 15 minutes on 2 cores, 5 GB of
# scratch space; 30 minutes and 11 GB more with --with-05).
#
#   bash scripts/mapping.sh [--with-05 | --only-05 | --only-real]
#
# 1. Simulated drives with exact poses along KITTI odometry trajectories that revisit
#    places (06: from frame ~835 on, 07: the loop at ~1,050; 05 with --with-05), each run
#    frame-to-frame, scan-to-map, scan-to-map with loop closure, and the same with the
#    shipped model's weights (25 % rejection).
# 2. The real drive kitti_raw_0005_even (reference poses, no loops): frame-to-frame and
#    scan-to-map, raw and deskewed, and the paired RPE differences (scripts/paired_rpe.py,
#    needs python3-numpy).
# Reports and pictures go to docs/mapping/, the scratch data to $PCL_WGICP_MAPPING_WORK
# (default /tmp/pcl_wgicp_mapping). Build first (scripts/build.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${PCL_WGICP_DATA_DIR:-../shared/data}
WORK=${PCL_WGICP_MAPPING_WORK:-/tmp/pcl_wgicp_mapping}
BIN=build/examples
OUT=docs/mapping
THREADS=${THREADS:-2}
sequences=(06 07)
[ "${1:-}" = "--with-05" ] && sequences+=(05)
[ "${1:-}" = "--only-05" ] && sequences=(05)
[ "${1:-}" = "--only-real" ] && sequences=()
for program in wgicp_simulate wgicp_mapping; do
  [ -x "$BIN/$program" ] || { echo "mapping.sh: $BIN/$program not built (scripts/build.sh)" >&2; exit 1; }
done
[ -d "$DATA/kitti_odometry_poses" ] || { echo "mapping.sh: no data at $DATA" >&2; exit 1; }
mkdir -p "$WORK" "$OUT"

# run <name> <sequence folder> <wgicp_mapping options...>: report and picture kept.
run() {
  local name=$1 folder=$2
  shift 2
  echo "== $name: wgicp_mapping $folder $*"
  /usr/bin/time -f "peak memory %M kB" -o "$WORK/$name.time" \
    "$BIN/wgicp_mapping" "$folder" -out "$WORK/$name" -threads "$THREADS" "$@" 2>/dev/null \
    | grep -v "^wrote"
  cat "$WORK/$name.time"
  mkdir -p "$OUT/$name"
  cp "$WORK/$name/report.txt" "$WORK/$name/loops.csv" "$OUT/$name/"
  cat "$WORK/$name.time" >> "$OUT/$name/report.txt"
  case "$name" in # the pictures MAPPING.md shows
    *loops* | real_scan_to_map_deskewed*) cp "$WORK/$name/map.png" "$OUT/$name/map.png" ;;
  esac
}

for s in "${sequences[@]+"${sequences[@]}"}"; do
  frames=$(wc -l < "$DATA/kitti_odometry_poses/$s.txt")
  seq="$WORK/sim$s"
  if [ ! -f "$seq/poses.txt" ]; then
    echo "== simulating KITTI $s ($frames frames)"
    "$BIN/wgicp_simulate" -out "$seq" -frames "$frames" -seed 1 -threads "$THREADS" \
      -sweep 0 -trajectory "$DATA/kitti_odometry_poses/$s.txt" > /dev/null 2>&1
  fi
  run "sim${s}_frame_to_frame" "$seq" -deskew off -keyframes 0 -no_loops
  run "sim${s}_scan_to_map" "$seq" -deskew off -no_loops
  run "sim${s}_loops" "$seq" -deskew off
  run "sim${s}_loops_weights" "$seq" -deskew off -model wgicp_default.wgnn -rejection 0.25
  if /usr/bin/python3 -c "import numpy" 2> /dev/null; then
    for r in loops loops_weights; do
      /usr/bin/python3 scripts/loop_stats.py "$seq" "$WORK/sim${s}_$r" | tee "$OUT/sim${s}_$r/loop_stats.txt"
    done
  fi
done
[ "${1:-}" = "--only-05" ] && exit 0

raw="$DATA/kitti_raw_0005_even"
run real_frame_to_frame "$raw" -deskew off -keyframes 0 -no_loops
run real_scan_to_map "$raw" -deskew off -no_loops
run real_frame_to_frame_deskewed "$raw" -keyframes 0 -no_loops -deskew on -frame_period 0.2
run real_scan_to_map_deskewed "$raw" -no_loops -deskew on -frame_period 0.2
run real_scan_to_map_deskewed_weights "$raw" -no_loops -deskew on -frame_period 0.2 \
  -model wgicp_default.wgnn -rejection 0.25
if /usr/bin/python3 -c "import numpy" 2> /dev/null; then
  reference="$raw/poses_reference.txt"
  {
    for b in real_scan_to_map real_frame_to_frame_deskewed real_scan_to_map_deskewed; do
      /usr/bin/python3 scripts/paired_rpe.py "$reference" "$WORK/real_frame_to_frame/poses.txt" \
        "$WORK/$b/poses.txt" --label-a frame_to_frame --label-b "$b"
    done
    # The model was trained on scans [0, 44) and selected on [44, 55) of this drive: its
    # held-out test pairs start at scan 55.
    /usr/bin/python3 scripts/paired_rpe.py "$reference" "$WORK/real_scan_to_map_deskewed/poses.txt" \
      "$WORK/real_scan_to_map_deskewed_weights/poses.txt" --label-a scan_to_map_deskewed \
      --label-b weights_25 --from-frame 55
  } | tee "$OUT/real_paired_rpe.txt"
else
  echo "mapping.sh: python3-numpy missing: no paired RPE differences" >&2
fi
echo "mapping.sh: reports and pictures in $OUT"
