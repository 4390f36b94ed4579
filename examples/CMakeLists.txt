# Every examples/<name>.cpp is one complete program. Installed programs carry an RPATH relative
# to themselves ($ORIGIN/../lib), so they run from any prefix without LD_LIBRARY_PATH.
file(GLOB PCL_WGICP_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The programs use the shared precompiled header (CMakeLists.txt).
foreach(source ${PCL_WGICP_EXAMPLE_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  pcl_wgicp_precompile_consumer(${name})
  target_link_libraries(${name} PRIVATE pcl_wgicp pcl_wgicp_warnings)
  set_target_properties(${name} PROPERTIES INSTALL_RPATH "${PCL_WGICP_PROGRAM_RPATH}")
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
endforeach()
