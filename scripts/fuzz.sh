#!/usr/bin/env bash
# Runs every libFuzzer target for a fixed time, at low priority, and prints executions,
# coverage and findings per target.
#   bash scripts/fuzz.sh [seconds-per-target=60] [build-dir=build-asan] [target...]
# The build dir is the ASan+UBSan+fuzzer build of scripts/sanitizers.sh (configured here when
# missing). Each run starts from fuzz/corpus/<target> (plus fuzz/regressions/<target>) and keeps
# what it finds in <build-dir>/fuzz-work/<target>; crashes land in
# <build-dir>/fuzz-artifacts/<target>/. Add a fixed crash input to fuzz/regressions/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
build="${2:-build-asan}"
shift $(( $# > 2 ? 2 : $# ))
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  targets=()
  for f in fuzz/fuzz_*.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi
[[ "${PCL_WGICP_FUZZ_PREBUILT:-0}" == 1 ]] || bash scripts/fuzz_replay.sh --build-only "$build"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
printf '%-18s %12s %8s %8s %8s %s\n' target executions exec/s cov ft findings
status=0
for t in "${targets[@]}"; do
  work="$build/fuzz-work/$t"
  artifacts="$build/fuzz-artifacts/$t"
  mkdir -p "$work" "$artifacts"
  seeds=("fuzz/corpus/$t")
  [[ -d "fuzz/regressions/$t" ]] && seeds+=("fuzz/regressions/$t")
  log="$build/fuzz-artifacts/$t.log"
  set +e
  nice -n 10 "$build/fuzz/$t" "$work" "${seeds[@]}" -max_total_time="$seconds" -timeout=10 \
       -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 -artifact_prefix="$artifacts/" \
       > "$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  speed=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  last=$(grep -E '#[0-9]+.*cov:' "$log" | tail -1)
  cov=$(sed -n 's/.*cov: \([0-9]*\).*/\1/p' <<< "$last")
  ft=$(sed -n 's/.*ft: \([0-9]*\).*/\1/p' <<< "$last")
  findings=$(find "$artifacts" -type f | wc -l)
  printf '%-18s %12s %8s %8s %8s %s\n' "$t" "$execs" "$speed" "${cov:-?}" "${ft:-?}" \
         "$findings (rc $rc)"
  [[ $rc -ne 0 ]] && status=1
done
exit $status
