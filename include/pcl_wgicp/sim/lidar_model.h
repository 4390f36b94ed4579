/*
 * pcl_wgicp — the beam pattern and noise of the simulated (HDL-64E-like) lidar.
 */
#pragma once

#include <vector>

namespace pcl_wgicp
{
namespace sim
{

/** \brief The beam pattern and noise of the simulated lidar. */
struct LidarModel {
  /** \brief Number of beams (default 64). */
  int num_beams = 64;
  /** \brief Elevation of the top beam in degrees (default +2.0). */
  double max_elevation_deg = 2.0;
  /** \brief Elevation of the bottom beam in degrees (default −24.9). */
  double min_elevation_deg = -24.9;
  /** \brief HDL-64E two-block spacing (default true): the upper half of the beams from
   * the top down to −8.33° (1/3° apart), the lower half from −8.83° to the bottom (1/2°
   * apart). With an odd beam count or false, beams are spaced uniformly. */
  bool hdl64_blocks = true;
  /** \brief Horizontal angle between firings in degrees (default 0.17; coarser is
   * faster). */
  double azimuth_step_deg = 0.17;
  /** \brief Returns closer than this are discarded, metres (default 2.5: the ego car).
   */
  double min_range = 2.5;
  /** \brief Returns beyond this are lost, metres (default 100). */
  double max_range = 100.0;
  /** \brief Standard deviation of the Gaussian range noise, metres (default 0.02). */
  double range_noise_stddev = 0.02;
  /** \brief Probability that a return is lost (default 0.02); grazing hits are lost
   * more often (up to +0.3 at 90° incidence) unless this is 0. */
  double dropout_probability = 0.02;

  /** \brief Beam elevations in radians, top beam first. */
  std::vector<double> beamElevations() const;

  /** \brief Number of firings per revolution. */
  int numColumns() const;
};

} // namespace sim
} // namespace pcl_wgicp
