#!/usr/bin/env bash
# Compares two builds' benchmarks on a noisy machine: per benchmark, the two builds run back to
# back in alternating order, PAIRS times (default 8), each run the median of 3 repetitions of at
# least 0.3 s; prints each benchmark's medians, the median of the paired ratios B / A and the 95 %
# t interval of the mean log ratio (scripts/bench_pairs.py).
#   bash scripts/bench_pairs.sh <build dir A> <build dir B> [out file]
# Both build dirs need -DPCL_WGICP_BUILD_BENCHMARKS=ON; real-data benchmarks read
# $PCL_WGICP_DATA_DIR (default ../shared/data next to the checkout).
set -euo pipefail
cd "$(dirname "$0")/.."
a="$1" b="$2" out="${3:-$(mktemp)}"
pairs="${PAIRS:-8}"
export PCL_WGICP_DATA_DIR="${PCL_WGICP_DATA_DIR:-$(pwd)/../shared/data}"
list=(
  "bench_registration BM_PclGicpAlign/voxel_mm:500$"
  "bench_registration BM_WgicpAlign/voxel_mm:500/threads:1$"
  "bench_registration BM_WgicpAlign/voxel_mm:250/threads:1$"
  "bench_registration BM_WgicpTotal/voxel_mm:500/threads:1$"
  "bench_registration BM_WgicpTotal/voxel_mm:250/threads:1$"
  "bench_registration BM_WgicpPreprocess/voxel_mm:500/threads:1$"
  "bench_registration BM_WgicpPreprocess/voxel_mm:250/threads:1$"
  "bench_registration BM_WgicpRejection/reject_pct:0$"
  "bench_registration BM_WgicpRejection/reject_pct:50$"
  "bench_registration BM_WgicpScaling/points:10000$"
  "bench_registration BM_WgicpScaling/points:40000$"
  "bench_weight_network BM_WeightNetworkForward/threads:1/"
  "bench_weight_network BM_WeightNetworkBackward/threads:1/"
  "bench_gradients BM_ForwardLinearize"
  "bench_gradients BM_ImplicitVjp"
  "bench_gradients BM_Backpropagate"
  "bench_gradients BM_ComputeGradients"
)
: > "$out"
i=0
for pair in $(seq 1 "$pairs"); do
  for entry in "${list[@]}"; do
    read -r program filter <<< "$entry"
    if (( (pair + i) % 2 )); then order="A B"; else order="B A"; fi
    i=$((i + 1))
    for side in $order; do
      dir="$a"
      [[ "$side" == B ]] && dir="$b"
      "$dir/bench/$program" --benchmark_filter="$filter" --benchmark_repetitions=3 \
        --benchmark_min_time=0.3 --benchmark_report_aggregates_only=true \
        --benchmark_format=json 2> /dev/null \
        | python3 -c "import json, sys
for x in json.load(sys.stdin)['benchmarks']:
    if x.get('aggregate_name') == 'median':
        print('$side', $pair, x['run_name'], x['real_time'])" >> "$out"
    done
  done
  echo "pair $pair of $pairs done" >&2
done
python3 scripts/bench_pairs.py "$out"
