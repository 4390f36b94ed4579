#!/usr/bin/env bash
# Replays the seed corpus and every regression input through each fuzz target once (-runs=0):
# a reader that crashes, leaks or trips a sanitizer on any of them fails this script. CI runs it.
#   bash scripts/fuzz_replay.sh [build-dir=build-asan]
#   PCL_WGICP_FUZZ_PREBUILT=1 bash scripts/fuzz_replay.sh <dir>   (targets in <dir>/fuzz/)
# The build dir is configured (clang-14, ASan+UBSan, -DPCL_WGICP_BUILD_FUZZERS=ON) and the
# targets built when needed; scripts/sanitizers.sh uses the same build dir.
set -euo pipefail
cd "$(dirname "$0")/.."
build_only=0
if [[ "${1:-}" == --build-only ]]; then build_only=1; shift; fi
build="${1:-build-asan}"
start=$(date +%s)
targets=()
for f in fuzz/fuzz_*.cpp; do targets+=("$(basename "$f" .cpp)"); done
# PCL_WGICP_FUZZ_PREBUILT=1: the targets are already in <build-dir>/fuzz/ (built elsewhere).
prebuilt="${PCL_WGICP_FUZZ_PREBUILT:-0}"
if [[ $prebuilt != 1 && ! -f "$build/CMakeCache.txt" ]]; then
  san="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
  cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++-14 \
        -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only" \
        -DPCL_WGICP_BUILD_FUZZERS=ON -DPCL_WGICP_BUILD_TESTS=OFF -DPCL_WGICP_BUILD_EXAMPLES=OFF \
        "-DCMAKE_CXX_FLAGS=$san" "-DCMAKE_EXE_LINKER_FLAGS=$san" "-DCMAKE_SHARED_LINKER_FLAGS=$san" \
        > /dev/null
fi
[[ $prebuilt == 1 ]] || cmake --build "$build" -j"${PCL_WGICP_JOBS:-$(nproc)}" --target "${targets[@]}"
[[ $build_only -eq 1 ]] && exit 0
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
for t in "${targets[@]}"; do
  inputs=("fuzz/corpus/$t")
  [[ -d "fuzz/regressions/$t" ]] && inputs+=("fuzz/regressions/$t")
  mapfile -t files < <(find "${inputs[@]}" -type f | sort)
  n=${#files[@]}
  # Files (not folders) as arguments: libFuzzer runs each once and writes nothing back.
  if ! "$build/fuzz/$t" -runs=0 -timeout=10 -rss_limit_mb=2048 "${files[@]}" \
       > "$build/fuzz/$t.replay.log" 2>&1; then
    tail -40 "$build/fuzz/$t.replay.log"
    echo "fuzz replay: $t FAILED"
    exit 1
  fi
  echo "fuzz replay: $t ok ($n inputs)"
done
echo "fuzz replay finished in $(( $(date +%s) - start )) s"
