// Mapping with loop closure (mapping/mapper.h): frames in, keyframes, loops, graph
// solves; the results are read in mapper_results.cpp.

#include <pcl_wgicp/mapping/mapper.h>

#include <pcl_wgicp/common/stopwatch.h>
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/mapping/pose_graph.h>

#include "mapper_impl.h"

#include <pcl/common/transforms.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcl_wgicp
{
namespace mapping
{

namespace
{

using common::Clock;
using common::msSince;

/** A symmetric positive definite information matrix from a Hessian that may be zero
 * (a failed registration) or nearly singular (a degenerate scene). */
core::Matrix6d
informationFrom(const core::Matrix6d& hessian, double scale)
{
  core::Matrix6d info = scale * 0.5 * (hessian + hessian.transpose());
  if (!info.allFinite())
    info.setZero();
  const double floor = std::max(1e-6 * info.trace() / 6.0, 1e-3);
  info.diagonal().array() += floor;
  return info;
}

void
checkOptions(const MappingOptions& o)
{
  if (o.odometry.method != odometry::RegistrationMethod::WGICP)
    throw std::invalid_argument("MappingOptions: the mapping runs on WGICP");
  if (!(o.information_scale > 0.0) || !(o.robust_scale > 0.0) || o.graph_iterations < 1
      || !(o.solve_correction >= 0.0))
    throw std::invalid_argument("MappingOptions: information and robust scales > 0 "
                                "and graph iterations >= 1 are required");
}

} // namespace

Mapper::Mapper(const MappingOptions& options)
{
  checkOptions(options);
  impl_.reset(new Impl(options));
}

Mapper::~Mapper() = default;

const odometry::FrameRecord&
Mapper::addFrame(const Cloud::ConstPtr& scan,
                 std::shared_ptr<const std::vector<float>> times)
{
  auto t = Clock::now();
  const odometry::FrameRecord& record
      = impl_->odometry.addFrame(scan, std::move(times));
  impl_->times.odometry += msSince(t);
  if (record.keyframe)
    impl_->addKeyframe(record);
  return record;
}

void
Mapper::Impl::addKeyframe(const odometry::FrameRecord& record)
{
  const auto& frame = odometry.getLastFrame();
  Keyframe k;
  k.frame = record.index;
  k.cloud = frame.cloud;
  k.weights = frame.weights;
  k.odometry_pose = record.pose;
  const std::size_t id = keyframes.size();
  if (id == 0) {
    graph.addNode(record.pose);
  } else {
    const Keyframe& prev = keyframes.back();
    k.path = prev.path
             + (record.pose.topRightCorner<3, 1>()
                - prev.odometry_pose.topRightCorner<3, 1>())
                   .norm();
    PoseGraphEdge edge;
    edge.from = id - 1;
    edge.to = id;
    edge.measurement = prev.odometry_pose.inverse() * record.pose;
    // The Hessian is for T_0_k <- Exp(xi) T_0_k; the edge's for T_{k-1}_k: xi =
    // Ad(T_0_{k-1}) xi'.
    const core::Matrix6d ad = core::adjointSE3(prev.odometry_pose);
    edge.information = informationFrom(ad.transpose() * record.hessian * ad,
                                       options.information_scale);
    graph.addNode(graph.getPose(id - 1) * edge.measurement);
    graph.addEdge(edge);
  }
  keyframes.push_back(k);

  if (!options.loops.enabled)
    return;
  auto t = Clock::now();
  std::vector<Eigen::Vector3f> points;
  points.reserve(k.cloud->size());
  for (const auto& p : *k.cloud)
    points.emplace_back(p.x, p.y, p.z);
  ScanContext descriptor(points, options.loops.descriptor);
  std::vector<ScanContextDatabase::Candidate> candidates;
  const std::size_t separation = options.loops.min_frame_separation;
  if (k.frame >= separation) {
    // (a) The database: the best descriptors among all older keyframes, preselected by
    // ring key.
    candidates = descriptors.query(descriptor,
                                   k.frame - separation + 1,
                                   options.loops.max_descriptor_distance,
                                   options.loops.candidates);
    // (b) The older keyframes the current estimate places within the search radius
    // (the nearest spatial_candidates of them), compared by descriptor: the ring key
    // cannot tell streets apart whose ground fills every ring.
    std::vector<std::pair<double, std::size_t>> near;
    const Eigen::Vector3d here = graph.getPose(id).topRightCorner<3, 1>();
    for (std::size_t j = 0; j < id && keyframes[j].frame + separation <= k.frame; ++j) {
      const double apart = (graph.getPose(j).topRightCorner<3, 1>() - here).norm();
      const double bound
          = options.loops.max_correction_absolute
            + options.loops.max_correction_ratio * (k.path - keyframes[j].path);
      if (apart <= options.loops.max_search_radius + bound)
        near.emplace_back(apart, j);
    }
    const std::size_t keep = std::min(near.size(), options.loops.spatial_candidates);
    std::partial_sort(near.begin(), near.begin() + keep, near.end());
    for (std::size_t n = 0; n < keep; ++n) {
      const Keyframe& other = keyframes[near[n].second];
      const bool listed
          = std::any_of(candidates.begin(), candidates.end(), [&](const auto& c) {
              return c.id == other.frame;
            });
      if (listed)
        continue;
      const ScanContext::Match m = descriptor.compare(other.descriptor);
      if (m.distance <= options.loops.max_descriptor_distance)
        candidates.push_back({ other.frame, m });
    }
    std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) {
      return a.match.distance < b.match.distance;
    });
    if (candidates.size() > options.loops.candidates)
      candidates.resize(options.loops.candidates);
  }
  descriptors.add(k.frame, descriptor);
  keyframes.back().descriptor = std::move(descriptor);
  times.descriptor += msSince(t);

  for (const auto& candidate : candidates) {
    t = Clock::now();
    // Database ids are frame indices; find the candidate's keyframe.
    const auto it = std::lower_bound(
        keyframes.begin(),
        keyframes.end(),
        candidate.id,
        [](const Keyframe& a, std::size_t frame) { return a.frame < frame; });
    if (it == keyframes.end() || it->frame != candidate.id)
      continue;
    const std::size_t match = static_cast<std::size_t>(it - keyframes.begin());
    const double apart = (graph.getPose(id).topRightCorner<3, 1>()
                          - graph.getPose(match).topRightCorner<3, 1>())
                             .norm();
    const double bound = options.loops.max_correction_absolute
                         + options.loops.max_correction_ratio * (k.path - it->path);
    if (apart > options.loops.max_search_radius + bound) {
      ++outside_search_radius;
      continue;
    }
    LoopRecord loop = verify(id, match, candidate.match);
    times.verification += msSince(t);
    loops.push_back(loop);
    if (!loop.accepted)
      continue;
    PoseGraphEdge edge;
    edge.from = match;
    edge.to = id;
    edge.measurement = loop.relative;
    edge.information
        = informationFrom(verifier.getHessian(), options.information_scale);
    edge.robust = true;
    graph.addEdge(edge);
    ++accepted;
    ++unsolved;
    // Solve now when the loop moves the keyframe noticeably or enough keyframes passed
    // since the last solve; the rest waits for the next loop or optimize().
    if (loop.correction > options.solve_correction
        || id >= solved_at + options.solve_interval)
      solve();
    break; // one loop per keyframe is enough; the next keyframes add more
  }
}

Mapper::Cloud::Ptr
Mapper::Impl::submap(std::size_t match, std::size_t query) const
{
  const int s = options.loops.submap_keyframes;
  const std::size_t newest_frame
      = keyframes[query].frame - options.loops.min_frame_separation / 2;
  const Eigen::Matrix4d to_match = keyframes[match].odometry_pose.inverse();
  Cloud::Ptr map(new Cloud);
  Cloud moved;
  const std::size_t lo = match >= static_cast<std::size_t>(s) ? match - s : 0;
  for (std::size_t j = lo; j <= match + s && j < keyframes.size(); ++j) {
    if (keyframes[j].frame > newest_frame && j != match)
      continue;
    const Eigen::Matrix4d T = to_match * keyframes[j].odometry_pose;
    pcl::transformPointCloud(*keyframes[j].cloud, moved, T.cast<float>());
    *map += moved;
  }
  const double voxel = options.odometry.voxel_size;
  if (voxel > 0.0)
    map = common::voxelDownsample<pcl::PointXYZI>(map, voxel);
  return map;
}

LoopRecord
Mapper::Impl::verify(std::size_t query, std::size_t match, const ScanContext::Match& m)
{
  LoopVerifier::Guesses guesses;
  guesses.push_back(graph.getPose(match).inverse() * graph.getPose(query));
  Eigen::Matrix4d from_yaw = Eigen::Matrix4d::Identity();
  from_yaw.topLeftCorner<3, 3>()
      = Eigen::AngleAxisd(m.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  guesses.push_back(from_yaw);
  LoopRecord loop = verifier.verify(keyframes[query].cloud,
                                    submap(match, query),
                                    guesses,
                                    keyframes[query].path - keyframes[match].path);
  loop.query = keyframes[query].frame;
  loop.match = keyframes[match].frame;
  loop.descriptor_distance = m.distance;
  loop.yaw_deg = m.yaw * 180.0 / M_PI;
  return loop;
}

void
Mapper::Impl::solve()
{
  const auto t = Clock::now();
  PoseGraphOptions o;
  o.max_iterations = options.graph_iterations;
  o.robust_scale = options.robust_scale;
  o.threads = std::max(1, options.odometry.threads);
  graph.optimize(o);
  unsolved = 0;
  solved_at = keyframes.empty() ? 0 : keyframes.size() - 1;
  times.optimisation += msSince(t);
}

void
Mapper::optimize()
{
  if (impl_->unsolved > 0)
    impl_->solve();
}

} // namespace mapping
} // namespace pcl_wgicp
