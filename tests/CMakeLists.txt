find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/test_<unit>.cpp is one gtest executable.
file(GLOB PCL_WGICP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${PCL_WGICP_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE pcl_wgicp pcl_wgicp_warnings GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE PCL_WGICP_DATA_DIR="${PCL_WGICP_DATA_DIR}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600)
endforeach()
