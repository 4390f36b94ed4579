# A downstream project: proves that find_package(pcl_wgicp 0.2) gives pcl_wgicp::pcl_wgicp and
# that the class works with a user's own point type. Built by scripts/check_install.sh against
# an install prefix; the program carries an RPATH to the library, so it runs without
# LD_LIBRARY_PATH. PCL_WGICP_VERSION_WANTED checks the version file (a too-new request fails).
cmake_minimum_required(VERSION 3.16)
project(pcl_wgicp_consumer LANGUAGES C CXX)
set(PCL_WGICP_VERSION_WANTED 0.2 CACHE STRING "Version asked of find_package(pcl_wgicp)")
find_package(pcl_wgicp ${PCL_WGICP_VERSION_WANTED} REQUIRED)
message(STATUS "pcl_wgicp ${pcl_wgicp_VERSION} from ${pcl_wgicp_DIR}")
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE pcl_wgicp::pcl_wgicp)
# The installed library's folder, in the build and the install RPATH.
set_target_properties(consumer PROPERTIES
  BUILD_RPATH "$<TARGET_FILE_DIR:pcl_wgicp::pcl_wgicp>"
  INSTALL_RPATH "$<TARGET_FILE_DIR:pcl_wgicp::pcl_wgicp>")
