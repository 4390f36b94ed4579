find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB PCL_WGICP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(PCL_WGICP_CORE_ONLY)
  # The tests of the core-only library (PCL_WGICP_CORE_ONLY): registration core, covariances,
  # network, parallel loops, readers, model files, fuzz regressions.
  set(PCL_WGICP_TEST_SOURCES)
  foreach(unit ${PCL_WGICP_CORE_ONLY_TESTS})
    list(APPEND PCL_WGICP_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_${unit}.cpp)
  endforeach()
endif()

# A Release build compiles the tests at PCL_WGICP_TESTS_OPTIMIZATION (CMakeLists.txt).
string(TOUPPER "${CMAKE_BUILD_TYPE}" build_type)
if(PCL_WGICP_TESTS_OPTIMIZATION AND build_type STREQUAL "RELEASE")
  set(PCL_WGICP_TESTS_OWN_OPTIMIZATION ON)
else()
  set(PCL_WGICP_TESTS_OWN_OPTIMIZATION OFF)
endif()
# pcl_wgicp_tests_optimize(<target>): the tests' optimisation, after the build type's flags
# (GCC and clang take the last -O).
function(pcl_wgicp_tests_optimize target)
  if(PCL_WGICP_TESTS_OWN_OPTIMIZATION)
    target_compile_options(${target} PRIVATE ${PCL_WGICP_TESTS_OPTIMIZATION})
  endif()
endfunction()

# pcl_wgicp_precompile_test(<target> <owner variable>): the tests use the programs' shared
# precompiled header (CMakeLists.txt) when they are compiled as the programs are. GCC takes the
# optimisation a precompiled header was built with over the command line's (an -O1 test batch
# with the -O3 header is the -O3 code, and as slow to compile), so tests at their own
# optimisation precompile their own headers: once for the test files of the core-only build or
# of one executable per file (the owner variable as in pcl_wgicp_precompile_shared), and not at
# all for the one batch of the default build, which would be its header's only user (86 s
# without one against 76 s plus 15 s with one, docs/BENCHMARKS.md).
function(pcl_wgicp_precompile_test target owner_variable)
  if(TARGET pcl_wgicp_consumer_pch AND NOT PCL_WGICP_TESTS_OWN_OPTIMIZATION)
    pcl_wgicp_precompile_consumer(${target})
  elseif(PCL_WGICP_CORE_ONLY)
    pcl_wgicp_precompile_shared(${target} ${owner_variable} <gtest/gtest.h>)
    set(${owner_variable} ${${owner_variable}} PARENT_SCOPE)
  elseif(NOT PCL_WGICP_UNITY_TESTS)
    pcl_wgicp_precompile_shared(${target} ${owner_variable} <gtest/gtest.h>
                                ${PCL_WGICP_CONSUMER_PCH_HEADERS})
    set(${owner_variable} ${${owner_variable}} PARENT_SCOPE)
  endif()
endfunction()

# Helpers every test may use (registration_test_utils.h: PCD loading and voxel filtering),
# compiled once: in the test batch when the tests are one executable, otherwise as a library.
file(GLOB PCL_WGICP_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)

function(pcl_wgicp_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE pcl_wgicp pcl_wgicp_warnings GTest::gtest_main)
  pcl_wgicp_tests_optimize(${name})
  if(NOT PCL_WGICP_UNITY_TESTS)
    target_link_libraries(${name} PRIVATE pcl_wgicp_test_support)
  endif()
  target_compile_definitions(${name} PRIVATE PCL_WGICP_DATA_DIR="${PCL_WGICP_DATA_DIR}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                             ${CMAKE_CURRENT_SOURCE_DIR}/support)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600)
endfunction()

if(PCL_WGICP_UNITY_TESTS)
  # One executable, compiled in batches of test files: each test file keeps its helpers in
  # a namespace of its own, so the files of a batch do not see each other's.
  pcl_wgicp_add_test(pcl_wgicp_tests ${PCL_WGICP_TEST_SOURCES} ${PCL_WGICP_TEST_SUPPORT_SOURCES})
  set(owner "")
  pcl_wgicp_precompile_test(pcl_wgicp_tests owner)
  # PCL_WGICP_UNITY_TEST_BATCHES batches (CMakeLists.txt), dealt to them in turn, the
  # registration's tests (test_wgicp*, the costliest to compile) first.
  set(dealt ${PCL_WGICP_TEST_SOURCES})
  list(FILTER dealt INCLUDE REGEX "/test_wgicp[^/]*[.]cpp$")
  set(rest ${PCL_WGICP_TEST_SOURCES})
  list(FILTER rest EXCLUDE REGEX "/test_wgicp[^/]*[.]cpp$")
  pcl_wgicp_unity_batches(pcl_wgicp_tests ${PCL_WGICP_UNITY_TEST_BATCHES} ${dealt} ${rest}
                          ${PCL_WGICP_TEST_SUPPORT_SOURCES})
else()
  # Every tests/test_<unit>.cpp is one gtest executable.
  set(owner "")
  foreach(source ${PCL_WGICP_TEST_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    pcl_wgicp_add_test(${name} ${source})
    pcl_wgicp_precompile_test(${name} owner)
  endforeach()
endif()

if(NOT PCL_WGICP_UNITY_TESTS)
  add_library(pcl_wgicp_test_support STATIC ${PCL_WGICP_TEST_SUPPORT_SOURCES})
  target_link_libraries(pcl_wgicp_test_support PUBLIC pcl_wgicp PRIVATE pcl_wgicp_warnings)
  target_include_directories(pcl_wgicp_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                             ${CMAKE_CURRENT_SOURCE_DIR}/support)
  pcl_wgicp_tests_optimize(pcl_wgicp_test_support)
  if(NOT PCL_WGICP_TESTS_OWN_OPTIMIZATION)
    pcl_wgicp_precompile_consumer(pcl_wgicp_test_support)
  endif()
endif()
