# Sourced by the scripts that configure a build tree: CMake's generator is Ninja when it is
# installed (it starts the longest compiles first; a clean build took 253 s against 282 s with
# Makefiles, docs/BENCHMARKS.md). A tree configured earlier keeps its generator, and a
# CMAKE_GENERATOR the caller set wins.
if [ -z "${CMAKE_GENERATOR:-}" ] && command -v ninja > /dev/null 2>&1; then
  export CMAKE_GENERATOR=Ninja
fi
