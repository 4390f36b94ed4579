cmake_minimum_required(VERSION 3.18) # unity batches by group (UNITY_BUILD_MODE GROUP)
# Debian's PCL config pulls in VTK/MPI, whose checks need the C language.
project(pcl_wgicp VERSION 0.2.0 LANGUAGES C CXX)

option(PCL_WGICP_BUILD_TESTS "Build the unit tests" ON)
option(PCL_WGICP_BUILD_EXAMPLES "Build the example programs" ON)
option(PCL_WGICP_BUILD_BENCHMARKS "Build the Google Benchmark suites" OFF)
option(PCL_WGICP_USE_CCACHE "Compile through ccache when it is installed" ON)
option(PCL_WGICP_WERROR "Treat compiler warnings as errors in our own targets" OFF)
option(PCL_WGICP_UNITY_BUILD "Compile the library's files in batches (a faster clean build)" ON)
set(PCL_WGICP_UNITY_BATCHES 2 CACHE STRING
    "Unity batches of the library and of the tests each (fewer: PCL's and Eigen's headers parsed fewer times; as many as cores: all cores busy)")
option(PCL_WGICP_UNITY_TESTS "Compile the tests in batches into one executable (else one per file)" ON)
option(PCL_WGICP_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
option(PCL_WGICP_PRECOMPILED_HEADERS
       "Parse PCL's, Eigen's and GoogleTest's headers once per target (precompiled headers)" ON)
# The sanitizer stage of CI (scripts/sanitizers.sh ci) instruments this part only: the PCL-free
# registration core, the network, the parallel loops and every reader of untrusted input.
option(PCL_WGICP_CORE_ONLY
       "Build only src/core, src/common, src/io and their tests (no PCL classes, programs)" OFF)
set(PCL_WGICP_CORE_ONLY_MODULES "core;common;io" CACHE STRING
    "With PCL_WGICP_CORE_ONLY: the folders of src/ to build (the TSan stage adds sim)")
set(PCL_WGICP_CORE_ONLY_TESTS
    "common;atomic_file;wgicp_core;weight_network;point_features;cell_neighbourhoods;model_io;model_path;model_cache;sequence_io;pose_formats;fuzz_regressions;deskew"
    CACHE STRING "With PCL_WGICP_CORE_ONLY: the tests/test_<unit>.cpp to build")
# ThreadSanitizer cannot see the synchronisation inside Debian's (uninstrumented) oneTBB, but it
# can see OpenMP's through libarcher: the sanitizer script's TSan build runs the same loops on
# OpenMP (common/parallel.h) to check the library's own code for races.
option(PCL_WGICP_PARALLEL_OPENMP "Run the parallel loops on OpenMP instead of oneTBB" OFF)
set(PCL_WGICP_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the real lidar data used by tests and tools (never copied into the project)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

if(PCL_WGICP_USE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(PCL_WGICP_CCACHE ccache)
  if(PCL_WGICP_CCACHE)
    # ccache caches compiles that use a precompiled header only with these sloppinesses.
    set(PCL_WGICP_CCACHE_LAUNCHER ${CMAKE_COMMAND} -E env
        CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
        ${PCL_WGICP_CCACHE})
    set(CMAKE_C_COMPILER_LAUNCHER ${PCL_WGICP_CCACHE_LAUNCHER})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${PCL_WGICP_CCACHE_LAUNCHER})
  endif()
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search registration io features filters)
find_package(Eigen3 REQUIRED NO_MODULE)
# OpenMP gives the default thread count (OMP_NUM_THREADS, omp_set_num_threads); the library's
# parallel loops run on oneTBB (common/parallel.h), which stays private to the library.
find_package(OpenMP REQUIRED COMPONENTS CXX)
if(NOT PCL_WGICP_PARALLEL_OPENMP)
  find_package(TBB REQUIRED)
endif()
# Ceres solves the mapping's pose graph (mapping/pose_graph.h); private to the library like
# oneTBB and Cairo.
find_package(Ceres REQUIRED)
# Cairo draws the pictures (PNG, SVG, PDF); it stays private to the library.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

set(PCL_WGICP_MODEL_INSTALL_DIR "${CMAKE_INSTALL_FULL_DATADIR}/pcl_wgicp/models")
# Installed programs find the library relative to themselves (<prefix>/bin -> <prefix>/lib), so an
# install tree or an extracted package runs anywhere without LD_LIBRARY_PATH.
file(RELATIVE_PATH PCL_WGICP_BIN_TO_LIB ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR})
set(PCL_WGICP_PROGRAM_RPATH "$ORIGIN/${PCL_WGICP_BIN_TO_LIB}")
file(RELATIVE_PATH PCL_WGICP_LIB_TO_MODEL_DIR ${CMAKE_INSTALL_FULL_LIBDIR} ${PCL_WGICP_MODEL_INSTALL_DIR})

# Warnings for our own targets only.
add_library(pcl_wgicp_warnings INTERFACE)
# GCC 12 reports false positives inside Eigen: -Warray-bounds in umeyama (which PCL's ICP
# headers instantiate in every translation unit using them) and -Wuse-after-free in
# dynamic-size expressions. -Wsubobject-linkage flags a class "in a header" that holds a type from
# an anonymous namespace; in a unity batch every file but the batch's own is such a "header".
target_compile_options(pcl_wgicp_warnings INTERFACE -Wall -Wextra
  $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds -Wno-use-after-free>
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<OR:$<BOOL:${PCL_WGICP_UNITY_BUILD}>,$<BOOL:${PCL_WGICP_UNITY_TESTS}>>>:-Wno-subobject-linkage>
  $<$<BOOL:${PCL_WGICP_WERROR}>:-Werror>)

# Precompiled headers: the third-party headers every translation unit parses. The library's
# own headers stay out of the library's set (its instantiation units define macros before
# including them); programs and tests also precompile the registration's public header.
set(PCL_WGICP_PCH_HEADERS <pcl/point_cloud.h> <pcl/point_types.h> <Eigen/Core>
    <Eigen/Geometry> <Eigen/StdVector> <algorithm> <cmath> <functional> <memory> <string>
    <vector>)
# pcl_wgicp_unity_batches(<target> <sources...>): compile the sources in
# PCL_WGICP_UNITY_BATCHES unity batches, dealt to them in turn (in the order given), so that
# the batches take about as long and end together.
function(pcl_wgicp_unity_batches target)
  set(index 0)
  foreach(source ${ARGN})
    math(EXPR batch "${index} % ${PCL_WGICP_UNITY_BATCHES}")
    set_source_files_properties(${source} TARGET_DIRECTORY ${target} PROPERTIES
                                UNITY_GROUP batch_${batch})
    math(EXPR index "${index} + 1")
  endforeach()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
endfunction()

function(pcl_wgicp_precompile target)
  if(PCL_WGICP_PRECOMPILED_HEADERS)
    target_precompile_headers(${target} PRIVATE ${PCL_WGICP_PCH_HEADERS} ${ARGN})
    # ccache caches clang's compiles against a precompiled header only when the header holds
    # no timestamp (the sanitizer builds).
    target_compile_options(${target} PRIVATE
                           "$<$<COMPILE_LANG_AND_ID:CXX,Clang>:SHELL:-Xclang -fno-pch-timestamp>")
  endif()
endfunction()

# pcl_wgicp_precompile_shared(<target> <owner variable> <extra headers...>): targets that share
# one precompiled header (the programs, the benchmarks, the tests one per file). The first, while
# the owner variable is empty, builds it and becomes the owner; the others reuse the owner's.
function(pcl_wgicp_precompile_shared target owner_variable)
  if(NOT PCL_WGICP_PRECOMPILED_HEADERS)
    return()
  endif()
  if(${owner_variable})
    target_precompile_headers(${target} REUSE_FROM ${${owner_variable}})
  else()
    pcl_wgicp_precompile(${target} ${ARGN})
    set(${owner_variable} ${target} PARENT_SCOPE)
  endif()
endfunction()

file(GLOB_RECURSE PCL_WGICP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(PCL_WGICP_CORE_ONLY)
  string(REPLACE ";" "|" PCL_WGICP_CORE_ONLY_REGEX "${PCL_WGICP_CORE_ONLY_MODULES}")
  list(FILTER PCL_WGICP_SOURCES INCLUDE REGEX
       "/src/(${PCL_WGICP_CORE_ONLY_REGEX})/|/src/model_path[.]cpp$")
  set(PCL_WGICP_BUILD_EXAMPLES OFF)
  set(PCL_WGICP_BUILD_BENCHMARKS OFF)
endif()
add_library(pcl_wgicp SHARED ${PCL_WGICP_SOURCES})
# Unity build: the library's files are compiled in batches, so PCL's and Eigen's headers are
# parsed, and their templates instantiated, once per batch instead of once per file. The
# explicit-instantiation units stay alone: each defines PCL_WGICP_COMPILING_INSTANTIATIONS
# before its first include to get the template bodies. So does the kd-tree's search: in a
# batch, a large unit, GCC inlines less into nanoflann's recursive search, and the
# registration executed 7 % more instructions (docs/BENCHMARKS.md).
if(PCL_WGICP_UNITY_BUILD)
  set(PCL_WGICP_BATCHED_SOURCES ${PCL_WGICP_SOURCES})
  list(FILTER PCL_WGICP_BATCHED_SOURCES EXCLUDE REGEX
       "/src/(wgicp_[^/]*|point_weight_estimation|core/kdtree)[.]cpp$")
  pcl_wgicp_unity_batches(pcl_wgicp ${PCL_WGICP_BATCHED_SOURCES})
endif()
add_library(pcl_wgicp::pcl_wgicp ALIAS pcl_wgicp)
pcl_wgicp_precompile(pcl_wgicp)
target_include_directories(pcl_wgicp PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(pcl_wgicp SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_link_libraries(pcl_wgicp PUBLIC ${PCL_LIBRARIES} Eigen3::Eigen OpenMP::OpenMP_CXX
                      PRIVATE $<$<NOT:$<BOOL:${PCL_WGICP_PARALLEL_OPENMP}>>:TBB::tbb>
                              PkgConfig::CAIRO Ceres::ceres ${CMAKE_DL_LIBS}
                              $<BUILD_INTERFACE:pcl_wgicp_warnings>)
if(PCL_WGICP_PARALLEL_OPENMP)
  target_compile_definitions(pcl_wgicp PRIVATE PCL_WGICP_PARALLEL_OPENMP)
endif()
target_compile_definitions(pcl_wgicp PUBLIC ${PCL_DEFINITIONS}
  # The library's loops are its parallel unit: Eigen's own OpenMP products inside them
  # would open nested teams.
  PRIVATE EIGEN_DONT_PARALLELIZE
          PCL_WGICP_MODEL_INSTALL_DIR="${PCL_WGICP_MODEL_INSTALL_DIR}"
          PCL_WGICP_LIB_TO_MODEL_DIR="${PCL_WGICP_LIB_TO_MODEL_DIR}"
          PCL_WGICP_MODEL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
target_compile_features(pcl_wgicp PUBLIC cxx_std_17)
set_target_properties(pcl_wgicp PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

# The tests before the programs: a build starts its longest compiles (the test batches)
# first.
if(PCL_WGICP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PCL_WGICP_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(PCL_WGICP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(PCL_WGICP_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# `cmake --install` and cpack install what is built (scripts/package.sh builds the library and
# the programs first) instead of building every test and benchmark.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)
# ---- install + export: find_package(pcl_wgicp 0.2) -> pcl_wgicp::pcl_wgicp, pkg-config pcl_wgicp.
# Components: "runtime" (library, programs, models, docs) and "dev" (headers, CMake, pkg-config).
set(PCL_WGICP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pcl_wgicp)
install(TARGETS pcl_wgicp EXPORT pcl_wgicpTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(TARGETS pcl_wgicp_warnings EXPORT pcl_wgicpTargets COMPONENT dev)
install(DIRECTORY include/pcl_wgicp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pcl_wgicp/models COMPONENT runtime)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(EXPORT pcl_wgicpTargets NAMESPACE pcl_wgicp:: DESTINATION ${PCL_WGICP_CMAKE_DIR}
        COMPONENT dev)
configure_package_config_file(cmake/pcl_wgicpConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicpConfig.cmake
  INSTALL_DESTINATION ${PCL_WGICP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicpConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicpConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicpConfigVersion.cmake
        DESTINATION ${PCL_WGICP_CMAKE_DIR} COMPONENT dev)
# pkg-config: the prefix is found from the .pc file's own place, so the file is relocatable.
file(RELATIVE_PATH PCL_WGICP_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(cmake/pcl_wgicp.pc.in ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicp.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicp.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT dev)

include(cmake/Packaging.cmake)
