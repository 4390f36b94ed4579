# A downstream project: proves that find_package(pcl_wgicp) gives pcl_wgicp::pcl_wgicp and
# that the class works with a user's own point type. Built by .ci/run against an install.
cmake_minimum_required(VERSION 3.16)
project(pcl_wgicp_consumer LANGUAGES C CXX)
find_package(pcl_wgicp REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE pcl_wgicp::pcl_wgicp)
