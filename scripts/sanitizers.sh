#!/usr/bin/env bash
# Sanitizer stage: (1) one clang-14 build with AddressSanitizer + UndefinedBehaviorSanitizer
# (build-asan, -O1) of the library, the fuzz targets and the unit tests of the readers, the
# model file, bad input, the registration core, the estimator, the network and the degenerate
# scenes, running them; (2) one ThreadSanitizer build (build-tsan) of the threaded code's tests
# (registration, covariances, network, estimator, simulator, the concurrency test), running
# them with LLVM's libomp and its TSan annotations (libarcher). Any report fails the stage.
#   bash scripts/sanitizers.sh [asan|tsan|all|ci]   (default all)
# ci (what .ci/run calls): the same two sanitizer builds of the core-only library
# (-DPCL_WGICP_CORE_ONLY=ON; not the PCL classes, odometry, mapping, simulator): ASan + UBSan of
# src/core, src/common and src/io (registration core, covariances, network, parallel loops, every
# reader of untrusted input) with their tests and the fuzz corpus replayed through the
# instrumented readers (scripts/fuzz_replay.sh); TSan of src/core, src/common, src/io and src/sim
# with the tests of the threaded code (loops, reductions, covariances, network, ray casting).
# PCL_WGICP_SANITIZE_ALL=1 builds and runs every unit test under ASan+UBSan (slow).
# Real-data tests skip here (PCL_WGICP_SANITIZE_DATA=1 runs them too, slow under ASan).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/generator.sh
what="${1:-all}"
jobs="${PCL_WGICP_JOBS:-$(nproc)}"
data_dir="$(pwd)/build-asan/no-data"
if [[ "${PCL_WGICP_SANITIZE_DATA:-0}" == 1 ]]; then data_dir="$(pwd)/../shared/data"; fi
common=(-DCMAKE_CXX_COMPILER=clang++-14
        -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only"
        -DPCL_WGICP_BUILD_EXAMPLES=OFF -DPCL_WGICP_BUILD_BENCHMARKS=OFF -DPCL_WGICP_WERROR=ON
        -DPCL_WGICP_UNITY_TESTS=OFF)
asan_tests=(test_sequence_io test_model_io test_model_path test_fuzz_regressions
            test_wgicp_bad_input test_wgicp_core test_point_weight_estimation
            test_weight_network test_point_features test_degenerate_scenes)
# The threaded code: registration (parallel correspondences / reductions), covariances, the
# network, the simulator, the weight estimator, and the concurrency test.
tsan_tests=(test_common test_wgicp_core test_wgicp test_wgicp_weights test_weight_network
            test_lidar_simulator test_point_weight_estimation test_concurrency)

asan_flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
tsan_flags="-fsanitize=thread -fno-omit-frame-pointer"
# configure <build dir> <sanitizer flags> <cmake arguments...>
configure() {
  local dir="$1" san="$2"
  shift 2
  cmake -S . -B "$dir" "$@" "-DCMAKE_CXX_FLAGS=$san" \
        "-DCMAKE_EXE_LINKER_FLAGS=$san" "-DCMAKE_SHARED_LINKER_FLAGS=$san" > /dev/null
}
use_asan_runtime() {
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1:detect_stack_use_after_return=1"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
}
# libomp's worker threads synchronise through the runtime, which TSan cannot see; the OMPT
# tool libarcher (LLVM) tells TSan about every OpenMP barrier, task and lock.
use_tsan_runtime() {
  local archer
  archer="$(ls /usr/lib/llvm-14/lib/libarcher.so 2>/dev/null || true)"
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:report_signal_unsafe=0:ignore_noninstrumented_modules=1:suppressions=$(pwd)/scripts/tsan.supp"
  if [[ -n "$archer" ]]; then
    export OMP_TOOL_LIBRARIES="$archer" ARCHER_OPTIONS="verbose=0"
  fi
  export OMP_NUM_THREADS="${OMP_NUM_THREADS:-4}"
}

stage_start=$(date +%s)
if [[ "$what" == ci ]]; then
  # No -g: the reports name functions (the symbolizer reads the symbol table), and the
  # objects stay small. One test executable (unity build) per sanitizer. Three tests of the
  # network take minutes instrumented (finite differences over every input and parameter, a
  # training loop; 131, 25 and 12 s under ASan): the full asan/tsan modes run them.
  ci_filter="-WeightNetwork.InputGradientMatchesFiniteDifferences:WeightNetwork.ParameterGradientMatchesFiniteDifferences:Adam.TrainsTheNetworkOnAToyTarget"
  ci_common=(-DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=Release
             "-DCMAKE_CXX_FLAGS_RELEASE=-O1"
             -DPCL_WGICP_CORE_ONLY=ON -DPCL_WGICP_WERROR=ON -DPCL_WGICP_DATA_DIR="$data_dir")
  t0=$(date +%s)
  configure build-asan-core "$asan_flags" "${ci_common[@]}" -DPCL_WGICP_BUILD_FUZZERS=ON
  cmake --build build-asan-core -j"$jobs"
  echo "== ASan+UBSan: core tests"
  (use_asan_runtime
   PCL_WGICP_DATA_DIR="$data_dir" build-asan-core/tests/pcl_wgicp_tests --gtest_brief=1 \
     --gtest_filter="$ci_filter")
  PCL_WGICP_FUZZ_PREBUILT=1 bash scripts/fuzz_replay.sh build-asan-core
  echo "ASan+UBSan (core) stage: $(( $(date +%s) - t0 )) s"
  t0=$(date +%s)
  # The threaded code: parallel loops, reductions, covariances, network, the simulator's rays.
  configure build-tsan-core "$tsan_flags" "${ci_common[@]}" -DPCL_WGICP_PARALLEL_OPENMP=ON \
            "-DPCL_WGICP_CORE_ONLY_MODULES=core;common;io;sim" \
            "-DPCL_WGICP_CORE_ONLY_TESTS=common;wgicp_core;weight_network;deskew;sim_sweep_traffic"
  cmake --build build-tsan-core -j"$jobs"
  echo "== TSan: core tests"
  (use_tsan_runtime
   PCL_WGICP_DATA_DIR="$data_dir" build-tsan-core/tests/pcl_wgicp_tests --gtest_brief=1 \
     --gtest_filter="$ci_filter")
  echo "TSan (core) stage: $(( $(date +%s) - t0 )) s"
  echo "sanitizers (ci) finished in $(( $(date +%s) - stage_start )) s"
  exit 0
fi
if [[ "$what" == all || "$what" == asan ]]; then
  t0=$(date +%s)
  configure build-asan "$asan_flags" "${common[@]}" -DPCL_WGICP_BUILD_FUZZERS=ON \
            -DPCL_WGICP_DATA_DIR="$data_dir"
  use_asan_runtime
  if [[ "${PCL_WGICP_SANITIZE_ALL:-0}" == 1 ]]; then
    cmake --build build-asan -j"$jobs"
    ctest --test-dir build-asan --output-on-failure -j"$jobs"
  else
    fuzzers=()
    for f in fuzz/fuzz_*.cpp; do fuzzers+=("$(basename "$f" .cpp)"); done
    cmake --build build-asan -j"$jobs" --target "${asan_tests[@]}" "${fuzzers[@]}"
    for t in "${asan_tests[@]}"; do
      echo "== ASan+UBSan: $t"
      PCL_WGICP_DATA_DIR="$data_dir" "build-asan/tests/$t" --gtest_brief=1
    done
  fi
  echo "ASan+UBSan stage: $(( $(date +%s) - t0 )) s"
fi
if [[ "$what" == all || "$what" == tsan ]]; then
  t0=$(date +%s)
  # The loops run on OpenMP here (PCL_WGICP_PARALLEL_OPENMP): Debian's oneTBB is not
  # instrumented, and TSan reports its internal task hand-over as races.
  configure build-tsan "$tsan_flags" "${common[@]}" -DPCL_WGICP_BUILD_FUZZERS=OFF \
            -DPCL_WGICP_PARALLEL_OPENMP=ON -DPCL_WGICP_DATA_DIR="$data_dir"
  cmake --build build-tsan -j"$jobs" --target "${tsan_tests[@]}"
  use_tsan_runtime
  for t in "${tsan_tests[@]}"; do
    echo "== TSan: $t"
    PCL_WGICP_DATA_DIR="$data_dir" "build-tsan/tests/$t" --gtest_brief=1
  done
  echo "TSan stage: $(( $(date +%s) - t0 )) s"
fi
echo "sanitizers finished in $(( $(date +%s) - stage_start )) s"
