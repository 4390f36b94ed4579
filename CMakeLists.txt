cmake_minimum_required(VERSION 3.18) # unity batches by group (UNITY_BUILD_MODE GROUP)
# C++ only: the C language was enabled for the checks of VTK's config (X11, MPI), which PCL's
# config no longer runs here (the find_package(PCL) below).
project(pcl_wgicp VERSION 0.2.0 LANGUAGES CXX)

option(PCL_WGICP_BUILD_TESTS "Build the unit tests" ON)
option(PCL_WGICP_BUILD_EXAMPLES "Build the example programs" ON)
option(PCL_WGICP_BUILD_BENCHMARKS "Build the Google Benchmark suites" OFF)
option(PCL_WGICP_USE_CCACHE "Compile through ccache when it is installed" ON)
option(PCL_WGICP_WERROR "Treat compiler warnings as errors in our own targets" OFF)
option(PCL_WGICP_UNITY_BUILD "Compile the library's files in batches (a faster clean build)" ON)
set(PCL_WGICP_UNITY_BATCHES 2 CACHE STRING
    "Unity batches of the library (fewer: PCL's and Eigen's headers parsed fewer times; as many as cores: all cores busy)")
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
# The tests: one batch compiles each template they share (Eigen's solvers, PCL's clouds and
# readers, GoogleTest's) once, and costs a quarter less than two batches; it is the longest
# compile of a build, and the library's files keep the other core busy meanwhile. The
# core-only build has few tests and deals them to two batches.
if(PCL_WGICP_CORE_ONLY)
  set(PCL_WGICP_UNITY_TEST_BATCHES_DEFAULT 2)
else()
  set(PCL_WGICP_UNITY_TEST_BATCHES_DEFAULT 1)
endif()
set(PCL_WGICP_UNITY_TEST_BATCHES ${PCL_WGICP_UNITY_TEST_BATCHES_DEFAULT} CACHE STRING
    "Unity batches of the tests (with PCL_WGICP_UNITY_TESTS)")
# The tests' own code (assertions, scenes, set-up) takes a small part of their run: a Release
# build compiles it at -O1, in 30 % less time than at -O3, and the test run is as long
# (docs/BENCHMARKS.md). What they test, the library, keeps the build type's flags, as do the
# programs and the benchmarks.
set(PCL_WGICP_TESTS_OPTIMIZATION "-O1" CACHE STRING
    "Optimisation of the tests' own code in Release builds (empty: the build type's flags)")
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
    set(CMAKE_CXX_COMPILER_LAUNCHER ${PCL_WGICP_CCACHE_LAUNCHER})
  endif()
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# PCL's pcl_io reads and writes the PCD files; its optional back-ends (VTK, OpenNI, OpenNI2, libusb)
# serve nothing here. Found, they would cost half of the configure time (VTK's config finds X11,
# MPI, Qt) and put their include folders and some forty libraries on every command line;
# libpcl_io.so loads its own dependencies. QUIET: PCL's config would warn of each back-end left
# out (a missing PCL is still an error).
set(pcl_io_backends VTK OpenNI OpenNI2 libusb)
foreach(package ${pcl_io_backends})
  set(CMAKE_DISABLE_FIND_PACKAGE_${package} ON)
endforeach()
find_package(PCL 1.10 REQUIRED QUIET COMPONENTS common kdtree search registration io features
             filters)
foreach(package ${pcl_io_backends})
  unset(CMAKE_DISABLE_FIND_PACKAGE_${package})
endforeach()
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
# What the programs, the tests and the benchmarks precompile on top of them.
set(PCL_WGICP_CONSUMER_PCH_HEADERS <pcl_wgicp/wgicp.h> <pcl/io/pcd_io.h>)
# pcl_wgicp_unity_batches(<target> <batches> <sources...>): compile the sources in
# <batches> unity batches, dealt to them in turn (in the order given), so that the batches
# take about as long and end together.
function(pcl_wgicp_unity_batches target batches)
  set(index 0)
  foreach(source ${ARGN})
    math(EXPR batch "${index} % ${batches}")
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
# one precompiled header (the core-only build's tests, one per file). The first, while the owner
# variable is empty, builds it and becomes the owner; the others reuse the owner's.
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

if(PCL_WGICP_CORE_ONLY)
  set(PCL_WGICP_BUILD_EXAMPLES OFF)
  set(PCL_WGICP_BUILD_BENCHMARKS OFF)
endif()

# The programs, the tests and the benchmarks include the registration's public header: they
# share one precompiled header of it and the third-party headers, built once by this target
# (its one source is an empty file); the tests only where they are compiled as the programs are
# (not in a Release build: PCL_WGICP_TESTS_OPTIMIZATION, tests/CMakeLists.txt). The headers of
# GoogleTest and Google Benchmark stay out of it: each is parsed by the one target that uses it
# (the tests are one batch). GCC uses the header in a target with definitions of its own (the
# tests' data folder) because no precompiled header mentions them (-Winvalid-pch warns
# otherwise; -Werror in CI fails).
if(PCL_WGICP_PRECOMPILED_HEADERS AND NOT PCL_WGICP_CORE_ONLY
   AND (PCL_WGICP_BUILD_TESTS OR PCL_WGICP_BUILD_EXAMPLES OR PCL_WGICP_BUILD_BENCHMARKS))
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicp_consumer_pch.cpp
       CONTENT "// The programs' and tests' precompiled header is built with this file.\n")
  add_library(pcl_wgicp_consumer_pch OBJECT EXCLUDE_FROM_ALL
              ${CMAKE_CURRENT_BINARY_DIR}/pcl_wgicp_consumer_pch.cpp)
  target_link_libraries(pcl_wgicp_consumer_pch PRIVATE pcl_wgicp pcl_wgicp_warnings)
  pcl_wgicp_precompile(pcl_wgicp_consumer_pch ${PCL_WGICP_CONSUMER_PCH_HEADERS})
endif()
# pcl_wgicp_precompile_consumer(<target>): a program, test or benchmark uses the shared
# precompiled header.
function(pcl_wgicp_precompile_consumer target)
  if(TARGET pcl_wgicp_consumer_pch)
    target_precompile_headers(${target} REUSE_FROM pcl_wgicp_consumer_pch)
  endif()
endfunction()

# The tests before the library and the programs. Ninja (1.11, Debian 12's) starts the jobs
# that are ready in the order build.ninja lists them, and CMake lists a folder's targets in the
# order the folders are added: so the test batch, the longest compile, starts first (as soon as
# its precompiled header is built, where it uses one), and the library's files keep the other
# core busy. With the library first, the test batch started only after every library file,
# 95 s into a 214 s build (docs/BENCHMARKS.md).
if(PCL_WGICP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(src)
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
