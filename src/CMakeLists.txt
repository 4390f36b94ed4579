# The library: every src/**/*.cpp (the core-only build: src/core, src/common, src/io).
# CMakeLists.txt adds this folder after tests/ (see there why).
file(GLOB_RECURSE PCL_WGICP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(PCL_WGICP_CORE_ONLY)
  string(REPLACE ";" "|" PCL_WGICP_CORE_ONLY_REGEX "${PCL_WGICP_CORE_ONLY_MODULES}")
  list(FILTER PCL_WGICP_SOURCES INCLUDE REGEX
       "/src/(${PCL_WGICP_CORE_ONLY_REGEX})/|/src/model_path[.]cpp$")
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
       "/src/(wgicp_[^/]*|core/kdtree)[.]cpp$")
  pcl_wgicp_unity_batches(pcl_wgicp ${PCL_WGICP_UNITY_BATCHES} ${PCL_WGICP_BATCHED_SOURCES})
endif()
add_library(pcl_wgicp::pcl_wgicp ALIAS pcl_wgicp)
pcl_wgicp_precompile(pcl_wgicp)
target_include_directories(pcl_wgicp PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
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
          PCL_WGICP_MODEL_SOURCE_DIR="${PROJECT_SOURCE_DIR}/models")
target_compile_features(pcl_wgicp PUBLIC cxx_std_17)
# The library stays at the top of the build tree, where it was before this folder had its own
# CMakeLists.txt.
set_target_properties(pcl_wgicp PROPERTIES VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR}
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
