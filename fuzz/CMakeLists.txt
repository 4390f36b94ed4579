# libFuzzer targets for every reader of untrusted input (clang only):
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DPCL_WGICP_BUILD_FUZZERS=ON
# The library is compiled with coverage instrumentation and ASan + UBSan; each fuzz_<reader>.cpp
# is one executable. scripts/fuzz.sh runs them, scripts/fuzz_replay.sh replays the corpus.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PCL_WGICP_BUILD_FUZZERS needs clang (libFuzzer): "
                      "-DCMAKE_CXX_COMPILER=clang++-14")
endif()

set(PCL_WGICP_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                              -fno-omit-frame-pointer)
target_compile_options(pcl_wgicp PRIVATE -fsanitize=fuzzer-no-link ${PCL_WGICP_FUZZ_SANITIZERS})
target_link_options(pcl_wgicp PUBLIC -fsanitize=address,undefined)

file(GLOB PCL_WGICP_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${PCL_WGICP_FUZZ_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${PCL_WGICP_FUZZ_SANITIZERS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${PCL_WGICP_FUZZ_SANITIZERS})
  target_link_libraries(${name} PRIVATE pcl_wgicp pcl_wgicp_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()
