/**
 * Deskewing (motion compensation) of spinning-lidar sweeps under constant velocity.
 *
 * A spinning lidar takes its points one azimuth after the other over one revolution
 * (SweepModel::period seconds) while the vehicle moves, so a raw scan is distorted by
 * the motion during the sweep (about 0.35 m at 3.5 m/s and 10 Hz). Each point's time
 * relative to the scan's reference time follows from its azimuth (sweepTime); with the
 * sensor's motion over one frame interval, T_prev_cur, assumed constant, the sensor at
 * time tau relative to the reference is Exp(tau / frame_period · log T_prev_cur) (the
 * SE(3) exponential, a screw motion), and a point is deskewed by that transform.
 *
 * KITTI's HDL-64E (the default model): the sweep starts at the back and turns clockwise
 * seen from above, covering 0.1 s; the scan's reference time is mid-sweep, when the
 * lidar faces forward (azimuth 0, the camera trigger).
 */
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief When a spinning lidar takes a point at a given azimuth. */
struct SweepModel {
  double period = 0.1;            ///< seconds per revolution, > 0
  double reference_azimuth = 0.0; ///< radians (0 = +x, counter-clockwise about +z): the
                                  ///< direction the lidar faces at the reference time
  bool clockwise = true;          ///< direction of rotation seen from above
};

/** \brief Time of a point at (x, y) (sensor frame, z up) relative to the reference
 * time, seconds, in [-period / 2, period / 2): the azimuth swept from the reference
 * direction in the direction of rotation, as a fraction of the revolution. The point at
 * the origin gets 0. */
double sweepTime(double x, double y, const SweepModel& sweep);

/** \brief Per-point times relative to the sweep's middle, in seconds, from a scan's
 * time field as the driver wrote it (absolute or relative; seconds, milliseconds,
 * microseconds or nanoseconds, told apart by the span of one sweep). Empty when the
 * stamps are all equal or none is finite (no timing to use); non-finite stamps give
 * NaN. \throws std::invalid_argument when they span more than 1 s (not one sweep) */
std::vector<float> sweepTimesFromStamps(const std::vector<double>& stamps);

/** \brief The sensor's motion during one sweep, tabulated over time: deskews points. */
class SweepMotion
{
public:
  /** \param[in] relative T_prev_cur, the sensor motion over one frame interval (pose of
   * the current scan's reference in the previous one's; p_prev = T p_cur)
   * \param[in] frame_period seconds between the two reference times, > 0
   * \param[in] sweep the lidar's timing
   * \param[in] bins time steps the motion is tabulated in (default 1024: 0.1 ms at
   * 10 Hz) \throws std::invalid_argument for a non-finite relative pose, period or
   * frame_period <= 0, or bins < 1 */
  SweepMotion(const Eigen::Matrix4d& relative,
              double frame_period,
              const SweepModel& sweep = SweepModel(),
              int bins = 1024);

  /** \brief The transform taking a point taken at time tau (relative to the reference)
   * into the reference sensor frame: Exp(tau / frame_period · log relative). */
  Eigen::Matrix4d at(double tau) const;

  /** \brief Deskew one point (sensor frame at its time → reference sensor frame) with
   * the tabulated transform of its time. Non-finite points are left as they are. */
  void apply(float& x, float& y, float& z) const;

  /** \brief Deskew one point taken at time tau (seconds relative to the reference, e.g.
   * from a per-point time field: sweepTimesFromStamps) instead of its azimuth's time;
   * a non-finite tau falls back on the azimuth (apply). */
  void applyAt(double tau, float& x, float& y, float& z) const;

private:
  SweepModel sweep_;
  Eigen::Matrix<double, 6, 1> twist_; ///< (omega, v) of the screw per frame interval
  double frame_period_;
  std::vector<Eigen::Matrix<float, 3, 4>,
              Eigen::aligned_allocator<Eigen::Matrix<float, 3, 4>>>
      table_;
};

} // namespace core
} // namespace pcl_wgicp
