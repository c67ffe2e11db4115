// SPDX-License-Identifier: MIT
// PCL 1.13 on the same submap clouds as features_bench.cpp, in the same run (built only with
// -DGLOSSY_BENCH_PCL=ON; PCL is no dependency of Glossy). Each benchmark times Glossy and PCL
// inside one iteration and reports both and their ratio.
#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/shot.h>
#include <pcl/keypoints/harris_3d.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>
#include <pcl/search/kdtree.h>

#include <chrono>

#include "features/cloud_bundle.hpp"
#include "features/harris.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"
#include "features/shot.hpp"
#include "registration/icp.hpp"
#include "submap_cloud.hpp"

namespace glossy::bench {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const std::vector<Eigen::Vector3f>& pts) {
  auto c = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : pts) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return c;
}

const Eigen::Vector3f kView(2.5f, 0, 0);

// Glossy's side: the cloud with its tree and normals (radius 0.15 m) already computed.
struct Ours {
  explicit Ours(const std::vector<Eigen::Vector3f>& p)
      : pts(p),
        memory(features::CloudBundle::RequiredBytes(p.size(), p.size())),
        arena(memory),
        normals(p.size()),
        responses(p.size()) {
    (void)tree.Init(arena, p.size());
    (void)scratch.Init(arena, p.size());
    (void)keypoints.Init(arena, p.size());
    (void)tree.Build(pts);
    features::EstimateNormals(tree, 0.15f, kView, scratch.indices, normals);
  }
  // The same normals as a PCL cloud, so that both sides start from identical inputs.
  pcl::PointCloud<pcl::Normal>::Ptr PclNormals() const {
    auto out = pcl::make_shared<pcl::PointCloud<pcl::Normal>>();
    for (const auto& n : normals)
      out->push_back(pcl::Normal(n.n.x(), n.n.y(), n.n.z(), n.curvature));
    return out;
  }
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  features::KdTree tree;
  features::ShotScratch scratch;
  alloc::FixedVector<features::Keypoint> keypoints;
  std::vector<features::Normal> normals;
  std::vector<float> responses;
};

void Report(benchmark::State& state, double ours, double pcl) {
  state.counters["glossy_ms"] = ours;
  state.counters["pcl_ms"] = pcl;
  state.counters["pcl_over_glossy"] = pcl / ours;
}

void Normals(benchmark::State& state) {
  const auto pts = SubmapCloud(0, 1);
  Ours g(pts);
  auto cloud = ToPcl(pts);
  pcl::PointCloud<pcl::Normal> out;
  double a = 0, b = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    (void)g.tree.Build(g.pts);
    features::EstimateNormals(g.tree, 0.15f, kView, g.scratch.indices, g.normals);
    auto t1 = Clock::now();
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(cloud);
    ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setRadiusSearch(0.15);
    ne.setViewPoint(kView.x(), kView.y(), kView.z());
    ne.compute(out);
    auto t2 = Clock::now();
    a = Ms(t0, t1);
    b = Ms(t1, t2);
  }
  Report(state, a, b);
}
BENCHMARK(Normals)
    ->Name("features/versus_pcl_normals_9600")
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

void Harris(benchmark::State& state) {
  const auto pts = SubmapCloud(0, 1);
  Ours g(pts);
  auto cloud = ToPcl(pts);
  const auto normals = g.PclNormals();
  pcl::PointCloud<pcl::PointXYZI> out;
  features::HarrisOptions o;
  o.radius = 0.3f;
  o.threshold = 1e-4f;
  double a = 0, b = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    features::HarrisKeypoints(g.tree, g.normals, o, g.scratch.indices, g.responses, g.keypoints);
    auto t1 = Clock::now();
    pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI> h;
    h.setInputCloud(cloud);
    h.setNormals(normals);
    h.setRadius(0.3f);
    h.setThreshold(1e-4f);
    h.setNonMaxSupression(true);
    h.setRefine(true);
    h.compute(out);
    auto t2 = Clock::now();
    a = Ms(t0, t1);
    b = Ms(t1, t2);
  }
  Report(state, a, b);
  state.counters["glossy_keypoints"] = static_cast<double>(g.keypoints.size());
  state.counters["pcl_keypoints"] = static_cast<double>(out.size());
}
BENCHMARK(Harris)
    ->Name("features/versus_pcl_harris_9600")
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

void Shot(benchmark::State& state) {
  const auto pts = SubmapCloud(0, 1);
  Ours g(pts);
  auto cloud = ToPcl(pts);
  const auto normals = g.PclNormals();
  auto keys = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (std::size_t k = 0; k < 512; ++k) keys->push_back(cloud->points[k * 18]);
  pcl::PointCloud<pcl::SHOT352> out;
  std::vector<features::ShotDescriptor> mine(512);
  double a = 0, b = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    for (std::size_t k = 0; k < 512; ++k) {
      const Eigen::Vector3f& c = g.pts[k * 18];
      features::LocalFrame f;
      benchmark::DoNotOptimize(
          features::ComputeShotAndFrame(g.tree, g.normals, c, 0.3f, g.scratch, f, mine[k]));
    }
    auto t1 = Clock::now();
    pcl::SHOTEstimation<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> shot;
    shot.setInputCloud(keys);
    shot.setSearchSurface(cloud);
    shot.setInputNormals(normals);
    shot.setRadiusSearch(0.3);
    shot.compute(out);
    auto t2 = Clock::now();
    a = Ms(t0, t1);
    b = Ms(t1, t2);
  }
  Report(state, a, b);
  // Same definition: the descriptors agree with PCL's on the same cloud and normals.
  double worst = 0;
  for (std::size_t k = 0; k < 512; ++k) {
    if (!std::isfinite(out[k].descriptor[0])) continue;
    for (std::size_t i = 0; i < 352; ++i)
      worst = std::max(worst, static_cast<double>(std::abs(out[k].descriptor[i] - mine[k][i])));
  }
  state.counters["max_abs_difference"] = worst;
}
BENCHMARK(Shot)
    ->Name("features/versus_pcl_shot_512_points")
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

void IcpPlane(benchmark::State& state) {
  const auto target_pts = SubmapCloud(0, 1);
  const auto source_pts = SubmapCloud(1.0f, 2);
  Ours g(target_pts);
  auto target = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (std::size_t i = 0; i < target_pts.size(); ++i) {
    pcl::PointNormal p;
    p.x = target_pts[i].x();
    p.y = target_pts[i].y();
    p.z = target_pts[i].z();
    p.normal_x = g.normals[i].n.x();
    p.normal_y = g.normals[i].n.y();
    p.normal_z = g.normals[i].n.z();
    target->push_back(p);
  }
  auto source = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (const auto& q : source_pts) {
    pcl::PointNormal p;
    p.x = q.x();
    p.y = q.y();
    p.z = q.z();
    source->push_back(p);
  }
  registration::IcpOptions o;
  o.method = registration::IcpOptions::Method::kPointToPlane;
  o.max_correspondence_m = 0.3f;
  registration::Mat4 guess = registration::Mat4::Identity();
  guess(0, 3) = 0.05;
  pcl::PointCloud<pcl::PointNormal> aligned;
  double a = 0, b = 0;
  int pcl_iterations = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    benchmark::DoNotOptimize(registration::Align(source_pts, g.tree, g.normals, guess, o).ok());
    auto t1 = Clock::now();
    pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal> icp;
    icp.setTransformationEstimation(
        pcl::make_shared<pcl::registration::TransformationEstimationPointToPlaneLLS<
            pcl::PointNormal, pcl::PointNormal>>());
    icp.setInputSource(source);
    icp.setInputTarget(target);
    icp.setMaxCorrespondenceDistance(0.3);
    icp.setMaximumIterations(50);
    icp.setTransformationEpsilon(1e-8);
    icp.align(aligned, guess.cast<float>());
    auto t2 = Clock::now();
    a = Ms(t0, t1);
    b = Ms(t1, t2);
    pcl_iterations = icp.nr_iterations_;
  }
  Report(state, a, b);
  state.counters["pcl_iterations"] = pcl_iterations;
}
BENCHMARK(IcpPlane)
    ->Name("features/versus_pcl_icp_point_to_plane_9600")
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace glossy::bench
