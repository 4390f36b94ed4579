// Uses the installed library with a point type of its own (not pre-compiled in the
// library): as for PCL's own classes, the template bodies are included too
// (impl/wgicp.hpp), and the class template is instantiated here, with no link error.
#include <pcl_wgicp/impl/wgicp.hpp>
#include <pcl_wgicp/wgicp.h>

#include <pcl/common/transforms.h>

#include <cmath>
#include <iostream>

struct EIGEN_ALIGN16 MyPoint {
  PCL_ADD_POINT4D;
  float weight; // picked up as the registration weight
  float ring;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};
POINT_CLOUD_REGISTER_POINT_STRUCT(
    MyPoint,
    (float, x, x)(float, y, y)(float, z, z)(float, weight, weight)(float, ring, ring))

int
main()
{
  pcl::PointCloud<MyPoint>::Ptr target(new pcl::PointCloud<MyPoint>);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      const float u = -4.0f + 0.2f * i, v = -4.0f + 0.2f * j;
      for (const auto& p : { Eigen::Vector3f(u, v, 0.1f * std::sin(u)),
                             Eigen::Vector3f(4.0f, u, 2.0f + 0.2f * v),
                             Eigen::Vector3f(u, 4.0f, 2.0f + 0.2f * v) }) {
        MyPoint q;
        q.x = p.x();
        q.y = p.y();
        q.z = p.z();
        q.weight = 1.0f;
        q.ring = 0.0f;
        target->push_back(q);
      }
    }
  Eigen::Affine3f motion(Eigen::AngleAxisf(0.05f, Eigen::Vector3f::UnitZ()));
  motion.translation() << 0.2f, -0.1f, 0.05f;
  pcl::PointCloud<MyPoint>::Ptr source(new pcl::PointCloud<MyPoint>);
  pcl::transformPointCloud(*target, *source, motion.inverse());

  pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<MyPoint, MyPoint> reg;
  reg.setInputSource(source);
  reg.setInputTarget(target);
  pcl::PointCloud<MyPoint> out;
  reg.align(out);
  const float err
      = (reg.getFinalTransformation() - motion.matrix()).cwiseAbs().maxCoeff();
  std::cout << "consumer: converged " << reg.hasConverged() << ", max entry error "
            << err << "\n";
  return reg.hasConverged() && err < 1e-3f ? 0 : 1;
}
