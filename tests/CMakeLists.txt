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

# pcl_wgicp_precompile_test(<target> <owner variable>): the tests use the shared
# precompiled header (CMakeLists.txt); the core-only build, which has no registration class,
# precompiles GoogleTest's instead, once (the owner variable as in pcl_wgicp_precompile_shared).
function(pcl_wgicp_precompile_test target owner_variable)
  if(TARGET pcl_wgicp_consumer_pch)
    pcl_wgicp_precompile_consumer(${target})
  else()
    pcl_wgicp_precompile_shared(${target} ${owner_variable} <gtest/gtest.h>)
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
  pcl_wgicp_precompile_consumer(pcl_wgicp_test_support)
endif()
