// Nearest-neighbour structures on the outdoor pair at a 0.25 m voxel (about 6.2k
// points): pcl::search::KdTree (FLANN, as PCL wraps it) against core::KdTree
// (nanoflann), for GICP's two query kinds: 1-NN of transformed source points and k = 20
// of the cloud's own points.
#include <pcl_wgicp/core/kdtree.h>

#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

namespace
{

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

std::string
dataDir()
{
  const char* env = std::getenv("PCL_WGICP_DATA_DIR");
  return env ? env : PCL_WGICP_DATA_DIR;
}

Cloud::Ptr
loadVoxelized(const std::string& name, float leaf)
{
  Cloud::Ptr raw(new Cloud), out(new Cloud);
  if (pcl::io::loadPCDFile(dataDir() + "/outdoor_pair/" + name, *raw) != 0)
    return out;
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(raw);
  grid.filter(*out);
  return out;
}

struct Pair {
  Cloud::Ptr source, target;
  pcl_wgicp::core::KdTree::Points source_points, target_points;
};

const Pair&
pair()
{
  static const Pair p = [] {
    Pair q;
    q.source = loadVoxelized("251371071.pcd", 0.25f);
    q.target = loadVoxelized("251370668.pcd", 0.25f);
    for (const auto& pt : *q.source)
      q.source_points.emplace_back(pt.x, pt.y, pt.z);
    for (const auto& pt : *q.target)
      q.target_points.emplace_back(pt.x, pt.y, pt.z);
    return q;
  }();
  return p;
}

bool
skipWithoutData(benchmark::State& state)
{
  if (pair().source->empty()) {
    state.SkipWithError("outdoor_pair data not found (set PCL_WGICP_DATA_DIR)");
    return true;
  }
  return false;
}

void
BM_PclKdTree(benchmark::State& state)
{
  if (skipWithoutData(state))
    return;
  const int k = static_cast<int>(state.range(0));
  pcl::search::KdTree<pcl::PointXYZ> tree;
  tree.setInputCloud(pair().target);
  pcl::Indices idx;
  std::vector<float> sq;
  const Cloud& queries = k == 1 ? *pair().source : *pair().target;
  for (auto _ : state)
    for (const auto& q : queries) {
      tree.nearestKSearch(q, k, idx, sq);
      benchmark::DoNotOptimize(idx.data());
    }
  state.SetItemsProcessed(state.iterations() * queries.size());
}

void
BM_CoreKdTree(benchmark::State& state)
{
  if (skipWithoutData(state))
    return;
  const int k = static_cast<int>(state.range(0));
  const int leaf = static_cast<int>(state.range(1));
  pcl_wgicp::core::KdTree tree;
  tree.build(pair().target_points, leaf);
  std::vector<int> idx(k);
  std::vector<float> sq(k);
  const auto& queries = k == 1 ? pair().source_points : pair().target_points;
  for (auto _ : state)
    for (const auto& q : queries) {
      if (k == 1)
        tree.nearest(q, 25.0f, idx[0], sq[0]);
      else
        tree.knn(q, k, idx.data(), sq.data());
      benchmark::DoNotOptimize(idx.data());
    }
  state.SetItemsProcessed(state.iterations() * queries.size());
}

void
BM_CoreKdTreeBuild(benchmark::State& state)
{
  if (skipWithoutData(state))
    return;
  for (auto _ : state) {
    pcl_wgicp::core::KdTree tree;
    tree.build(pair().target_points, static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(tree.size());
  }
}

void
BM_PclKdTreeBuild(benchmark::State& state)
{
  if (skipWithoutData(state))
    return;
  for (auto _ : state) {
    pcl::search::KdTree<pcl::PointXYZ> tree;
    tree.setInputCloud(pair().target);
    benchmark::DoNotOptimize(&tree);
  }
}

} // namespace

BENCHMARK(BM_PclKdTree)->Arg(1)->Arg(20)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CoreKdTree)
    ->ArgsProduct({ { 1, 20 }, { 4, 8, 10, 16, 32 } })
    ->ArgNames({ "k", "leaf" })
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CoreKdTreeBuild)->Arg(10)->Arg(16)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PclKdTreeBuild)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
