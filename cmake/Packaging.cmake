# Debian packages through CPack (`cpack -G DEB` in the build folder, or scripts/package.sh):
#   pcl-wgicp      the library, the programs, the shipped models and the documentation
#   pcl-wgicp-dev  headers, CMake package (find_package(pcl_wgicp 0.2)) and pkg-config file
# Run-time dependencies of the binaries (libpcl-*1.13, libgomp1, libcairo2, libstdc++6, ...) come
# from dpkg-shlibdeps; the headers need Debian 12's PCL and Eigen development packages (nanoflann is
# used inside the library only, src/core/kdtree.cpp).
set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "pcl-wgicp")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "pcl_wgicp developers")
set(CPACK_PACKAGE_CONTACT "pcl_wgicp developers <pcl-wgicp@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Weighted, differentiable Generalized-ICP for the Point Cloud Library")
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION "science")
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://pointclouds.org")

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME "pcl-wgicp")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "fonts-dejavu-core")
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION "Weighted, differentiable Generalized-ICP for PCL
 A drop-in replacement for pcl::GeneralizedIterativeClosestPoint with per-point
 weights, soft correspondences, pose gradients and a learned weight network, plus
 the odometry, alignment, weight, simulation, training and evaluation programs.")

set(CPACK_DEBIAN_DEV_PACKAGE_NAME "pcl-wgicp-dev")
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "pcl-wgicp (= ${PROJECT_VERSION}), libpcl-dev (>= 1.13), libeigen3-dev (>= 3.3)")
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION "libdevel")
set(CPACK_DEBIAN_DEV_DESCRIPTION "Weighted, differentiable Generalized-ICP for PCL (development files)
 Headers, the CMake package (find_package(pcl_wgicp 0.2)) and the pkg-config file.")
include(CPack)
