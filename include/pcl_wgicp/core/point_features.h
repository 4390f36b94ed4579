/**
 * The weight network's per-point input features (docs/ARCHITECTURE.md §4), computed
 * from a point in the sensor frame and the eigen-decomposition of its raw
 * (unregularised) neighbourhood covariance, as core::decomposeCovariance gives it.
 * The neighbourhood is the k nearest neighbours (FeatureNeighbourhood::nearest) or
 * the block of grid cells around the point (FeatureNeighbourhood::cells, whose
 * feature names carry the prefix cell_); the formulas are the same.
 *
 * In input order (docs/MODEL_FORMAT.md):
 *   0 x, 1 y, 2 z, 3 range         sensor-frame coordinates and |p|, in units of
 *                                   kPointFeatureLengthScale (10 m)
 *   4 linearity  (l1 - l2) / l1     with l1 >= l2 >= l3 the covariance eigenvalues
 *   5 planarity  (l2 - l3) / l1
 *   6 scattering l3 / l1            (4 + 5 + 6 sum to 1)
 *   7 normal_z_abs |n . z|          n the eigenvector of l3 (the surface normal)
 *   8 log_eigen_sum ln(l1 + l2 + l3 + 1e-10 m^2)
 *   9 curvature  l3 / (l1 + l2 + l3)  PCL's surface curvature (NormalEstimation's)
 *  [10 intensity]                   the raw intensity, when the cloud has one
 * That is 10 inputs (the default architecture's) and 11 with intensity. The model
 * stores each feature's mean and std; the network standardises.
 */
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Length unit of the x, y, z and range features, in metres. */
constexpr double kPointFeatureLengthScale = 10.0;

/** \brief Added to the eigenvalue sum (m^2) so its logarithm is always finite. */
constexpr double kEigenSumFloor = 1e-10;

/** \brief Number of features without intensity. */
constexpr int kNumGeometricFeatures = 10;

/** \brief Feature count: 10 geometric, 11 with intensity. */
inline int
numPointFeatures(bool with_intensity)
{
  return kNumGeometricFeatures + (with_intensity ? 1 : 0);
}

/** \brief The neighbourhood whose covariance gives the shape features (4 to 9). */
enum class FeatureNeighbourhood {
  /** The k nearest neighbours (k = 20), the GICP covariance's own neighbourhood:
   * names "linearity", "planarity", ... */
  nearest,
  /** The 3 x 3 x 3 block of 1 m cells around the point (core/cell_neighbourhoods.h),
   * computed without a k-NN search: names "cell_linearity", "cell_planarity", ...;
   * feature 6 is the point's distance from the block's plane, "cell_plane_offset"
   * (metres), instead of the scattering, which 4 and 5 determine (4 + 5 + 6 = 1). */
  cells
};

/** \brief The feature names in input order, as stored in model files. */
inline std::vector<std::string>
pointFeatureNames(bool with_intensity,
                  FeatureNeighbourhood neighbourhood = FeatureNeighbourhood::nearest)
{
  std::vector<std::string> names = { "x", "y", "z", "range" };
  const bool cells = neighbourhood == FeatureNeighbourhood::cells;
  const std::string prefix = cells ? "cell_" : "";
  for (const char* shape : { "linearity",
                             "planarity",
                             cells ? "plane_offset" : "scattering",
                             "normal_z_abs",
                             "log_eigen_sum",
                             "curvature" })
    names.push_back(prefix + shape);
  if (with_intensity)
    names.emplace_back("intensity");
  return names;
}

/** \brief Which of the feature lists pointFeatureNames gives `names` is.
 * \return false when it is none of them */
inline bool
parseFeatureNames(const std::vector<std::string>& names,
                  FeatureNeighbourhood& neighbourhood,
                  bool& with_intensity)
{
  for (const FeatureNeighbourhood nb :
       { FeatureNeighbourhood::nearest, FeatureNeighbourhood::cells })
    for (const bool intensity : { false, true })
      if (names == pointFeatureNames(intensity, nb)) {
        neighbourhood = nb;
        with_intensity = intensity;
        return true;
      }
  return false;
}

/** \brief The geometric features of one point.
 * \param[in] point the point in the sensor frame, metres
 * \param[in] eigenvalues its raw neighbourhood covariance's eigenvalues, ascending, m^2
 * \param[in] normal the unit eigenvector of the smallest eigenvalue
 * \param[out] out kNumGeometricFeatures values
 */
template <typename Scalar>
inline void
computePointFeatures(const Eigen::Vector3d& point,
                     const Eigen::Vector3d& eigenvalues,
                     const Eigen::Vector3d& normal,
                     Scalar* out)
{
  const double l1 = std::max(eigenvalues(2), 0.0);
  const double l2 = std::max(eigenvalues(1), 0.0);
  const double l3 = std::max(eigenvalues(0), 0.0);
  const double inv_scale = 1.0 / kPointFeatureLengthScale;
  out[0] = static_cast<Scalar>(point.x() * inv_scale);
  out[1] = static_cast<Scalar>(point.y() * inv_scale);
  out[2] = static_cast<Scalar>(point.z() * inv_scale);
  out[3] = static_cast<Scalar>(point.norm() * inv_scale);
  const double sum = l1 + l2 + l3;
  if (l1 > 0.0) {
    out[4] = static_cast<Scalar>((l1 - l2) / l1);
    out[5] = static_cast<Scalar>((l2 - l3) / l1);
    out[6] = static_cast<Scalar>(l3 / l1);
    out[9] = static_cast<Scalar>(l3 / sum);
  } else { // all neighbours coincide: no direction stands out
    out[4] = Scalar(0);
    out[5] = Scalar(0);
    out[6] = Scalar(1);
    out[9] = static_cast<Scalar>(1.0 / 3.0);
  }
  out[7] = static_cast<Scalar>(std::abs(normal.z()));
  out[8] = static_cast<Scalar>(std::log(sum + kEigenSumFloor));
}

/** \brief The feature a cell model has in the place of the scattering: the point's
 * distance from its block's plane, metres (core::computeCellNeighbourhoods); callers
 * overwrite it after computePointFeatures. */
constexpr int kCellPlaneOffsetFeature = 6;

/** \brief The features of one point with intensity (numPointFeatures(true) values). */
template <typename Scalar>
inline void
computePointFeatures(const Eigen::Vector3d& point,
                     const Eigen::Vector3d& eigenvalues,
                     const Eigen::Vector3d& normal,
                     double intensity,
                     Scalar* out)
{
  computePointFeatures(point, eigenvalues, normal, out);
  out[kNumGeometricFeatures] = static_cast<Scalar>(intensity);
}

} // namespace core
} // namespace pcl_wgicp
