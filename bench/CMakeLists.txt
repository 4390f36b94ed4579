find_package(benchmark REQUIRED)
# Every bench/bench_<suite>.cpp is one Google Benchmark executable.
file(GLOB PCL_WGICP_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
# The suites use the shared precompiled header (CMakeLists.txt).
foreach(source ${PCL_WGICP_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE pcl_wgicp pcl_wgicp_warnings benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE PCL_WGICP_DATA_DIR="${PCL_WGICP_DATA_DIR}")
  pcl_wgicp_precompile_consumer(${name})
endforeach()
