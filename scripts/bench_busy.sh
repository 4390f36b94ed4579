#!/usr/bin/env bash
# The 1- and 2-thread benchmark cases, first on the quiet machine, then with a background
# process spinning on one core (a plain `while :; do :; done` shell loop at normal priority,
# and again at nice 19): registration (outdoor pair, 0.25 m voxel), the weight estimator
# and the weight network. Prints the medians of 5 repetitions and the 2-thread / 1-thread
# ratio of each case. Usage: scripts/bench_busy.sh [bench folder, default build/bench]
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${1:-build/bench}
export PCL_WGICP_DATA_DIR=${PCL_WGICP_DATA_DIR:-$(cd .. && pwd)/shared/data}

run() { # binary filter
  "$bench/$1" --benchmark_filter="$2" --benchmark_repetitions=5 \
    --benchmark_report_aggregates_only=true 2>/dev/null | awk '/_median/ {print $1, $2, $3}'
}
cases() {
  run bench_registration 'BM_WgicpTotal/voxel_mm:250|BM_WgicpPreprocess/voxel_mm:250|BM_WgicpAlign/voxel_mm:250|BM_WgicpSwapOdometry/voxel_mm:250'
  run bench_weight_estimation 'BM_PointWeightEstimation'
  run bench_weight_network 'BM_WeightNetworkForward|BM_WeightNetworkBackward/threads:./input_grad:0'
}
ratios() { # pair each threads:2 line with its threads:1 line
  awk '{name=$1; sub(/_median$/, "", name); t[name]=$2; u[name]=$3; order[++n]=name}
       END {for (i = 1; i <= n; i++) { k = order[i]; printf "%-62s %9s %s", k, t[k], u[k];
              if (k ~ /threads:2/) { o = k; sub(/threads:2/, "threads:1", o);
                if (o in t) printf "   2/1 threads = %.2f", t[k] / t[o] }
              printf "\n" } }'
}

spin() { nice -n "$1" sh -c 'while :; do :; done' >/dev/null 2>&1 & echo $!; }

echo "== quiet (load average: $(cut -d' ' -f1-3 /proc/loadavg))"
cases | ratios
for n in 0 19; do
  pid=$(spin "$n")
  trap 'kill $pid 2>/dev/null || true' EXIT
  sleep 1
  echo "== one core busy: spinner at nice $n"
  cases | ratios
  kill "$pid"
  trap - EXIT
done
