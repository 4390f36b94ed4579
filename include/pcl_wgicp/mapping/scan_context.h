/**
 * Scan Context: a rotation-aware place descriptor for 3D lidar scans, after
 * G. Kim and A. Kim, "Scan Context: Egocentric Spatial Descriptor for Place
 * Recognition within 3D Point Cloud Map", IROS 2018.
 *
 * The horizontal plane around the sensor is split into `rings` radial bins (equal
 * widths up to max_radius) and `sectors` azimuthal bins (equal angles, sector 0
 * starting at azimuth 0 = the sensor's +x axis, counter-clockwise about +z). Each bin
 * holds the largest z + height_offset of the points in it (clamped at 0); empty bins
 * hold 0. A yaw of the sensor becomes a circular shift of the columns (sectors), so
 * two descriptors are compared under every column shift and the best one also gives
 * the relative yaw.
 */
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pcl_wgicp
{
namespace mapping
{

/** \brief How a scan is binned into a Scan Context. */
struct ScanContextParameters {
  int rings = 20;           ///< radial bins, >= 1
  int sectors = 60;         ///< azimuthal bins, >= 1 (60: 6 degrees each)
  double max_radius = 80.0; ///< metres, > 0; points with a larger xy range are ignored
  double height_offset = 2.0; ///< metres added to z (sensor frame, z up) so the ground
                              ///< is > 0; a bin holds max(z + offset, 0)
};

/** \brief The Scan Context descriptor of one scan (a rings x sectors matrix). */
class ScanContext
{
public:
  /** \brief The result of comparing two descriptors. */
  struct Match {
    /** \brief Mean over the column pairs where both columns are non-empty of
     * (1 - cosine similarity), in [0, 1]; 1 when no pair is non-empty. */
    double distance = 1.0;
    /** \brief The best column shift, in [0, sectors): column j of this descriptor
     * is matched with column (j + shift) mod sectors of the other one. */
    int shift = 0;
    /** \brief The relative yaw, radians, in (-pi, pi]: shift * 2 pi / sectors,
     * wrapped. It is the rotation about z from this scan's sensor frame into the other
     * scan's sensor frame: T_other_this ~= R_z(yaw), i.e. p_other ~= R_z(yaw) p_this,
     * to within one sector. Example: q_i = R_z(psi)^T p_i (the same place seen by a
     * sensor yawed by psi) gives ScanContext(q).compare(ScanContext(p)).yaw ~= psi. */
    double yaw = 0.0;
  };

  /** \brief An empty descriptor (0 x 0 matrix); empty() is true. */
  ScanContext() = default;

  /** \brief The descriptor of a scan.
   * \param[in] points the scan in the sensor frame (x forward, z up), metres;
   * non-finite points are skipped
   * \param[in] parameters the binning (defaults: 20 rings, 60 sectors, 80 m, +2 m)
   * \throws std::invalid_argument when rings or sectors < 1, or max_radius is not a
   * finite number > 0, or height_offset is not finite
   */
  explicit ScanContext(const std::vector<Eigen::Vector3f>& points,
                       const ScanContextParameters& parameters = {});

  /** \brief True when no bin is occupied (no usable point, or default-constructed). */
  bool empty() const;

  /** \brief The rings x sectors matrix (row = ring, column = sector); 0 x 0 for a
   * default-constructed descriptor. */
  const Eigen::MatrixXf& matrix() const
  {
    return matrix_;
  }

  /** \brief Per ring, the fraction of occupied (> 0) sectors, in [0, 1]; invariant to
   * yaw. Length rings (0 for a default-constructed descriptor). */
  const Eigen::VectorXf& ringKey() const
  {
    return ring_key_;
  }

  /** \brief Compare with another descriptor under every column shift and keep the best.
   * \param[in] other a descriptor made with the same rings and sectors
   * \return distance 1 (shift 0, yaw 0) when either descriptor is empty
   * \throws std::invalid_argument when both are non-empty and their sizes differ
   */
  Match compare(const ScanContext& other) const;

private:
  Eigen::MatrixXf matrix_;
  Eigen::VectorXf ring_key_;
  Eigen::VectorXf column_norms_; ///< L2 norm of each column, cached for compare()
};

/** \brief Keeps the descriptors of keyframes and finds loop-closure candidates. */
class ScanContextDatabase
{
public:
  /** \brief A candidate place: the keyframe id and how well it matches. */
  struct Candidate {
    std::size_t id = 0;
    ScanContext::Match match;
  };

  /** \brief An empty database for descriptors made with these parameters.
   * \throws std::invalid_argument for bad parameters (as ScanContext) */
  explicit ScanContextDatabase(const ScanContextParameters& parameters = {});

  /** \brief Add the descriptor of keyframe `id`.
   * \param[in] id keyframe id, strictly larger than every id added before
   * \param[in] descriptor its descriptor (may be empty: it then never matches)
   * \throws std::invalid_argument when id is not increasing, or a non-empty
   * descriptor's size does not match the database parameters
   */
  void add(std::size_t id, ScanContext descriptor);

  /** \brief Number of descriptors stored. */
  std::size_t size() const
  {
    return entries_.size();
  }

  /** \brief Loop-closure candidates for a descriptor.
   *
   * Among the entries with id < max_id (so recent frames can be excluded), take the
   * max(preselect, count) nearest by ring-key L2 distance (brute force), rank them by
   * ScanContext::compare() and keep those with distance <= max_distance.
   * \param[in] descriptor the query (an empty query gives no candidates)
   * \param[in] max_id only entries with id < max_id are considered
   * \param[in] max_distance largest accepted compare() distance, in [0, 1]
   * \param[in] count most candidates returned (default 1)
   * \param[in] preselect how many ring-key neighbours are compared (default 10)
   * \return the candidates, best (smallest distance) first, ties by smaller id
   */
  std::vector<Candidate> query(const ScanContext& descriptor,
                               std::size_t max_id,
                               double max_distance,
                               std::size_t count = 1,
                               std::size_t preselect = 10) const;

private:
  struct Entry {
    std::size_t id;
    ScanContext descriptor;
  };
  ScanContextParameters parameters_;
  std::vector<Entry> entries_;
};

} // namespace mapping
} // namespace pcl_wgicp
