// SPDX-License-Identifier: MIT
// features/ benchmarks on a 9,600-point submap-like cloud (96 beams × 100 scans of a profiling
// sonar over a bumpy floor with a box), single-threaded: normals, SHOT, ICP, words, GloSSy.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "features/cloud_bundle.hpp"
#include "features/harris.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"
#include "features/shot.hpp"
#include "registration/icp.hpp"
#include "saliency/glossy.hpp"
#include "saliency/vocabulary.hpp"
#include "submap_cloud.hpp"

namespace glossy::features {
namespace {

using bench::SubmapCloud;

struct Submap {
  explicit Submap(float shift = 0)
      : points(SubmapCloud(shift, 1)),
        memory(CloudBundle::RequiredBytes(points.size(), points.size())),
        arena(memory) {
    ok = tree.Init(arena, points.size()).ok() && scratch.Init(arena, points.size()).ok() &&
         tree.Build(points).ok();
    normals.resize(points.size());
    EstimateNormals(tree, 0.15f, Eigen::Vector3f(2.5f, 0, 0), scratch.indices, normals);
  }
  std::vector<Eigen::Vector3f> points;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  KdTree tree;
  ShotScratch scratch;
  std::vector<Normal> normals;
  bool ok = false;
};

void Normals(benchmark::State& state) {
  Submap m;
  for (auto _ : state) {
    if (!m.tree.Build(m.points).ok()) state.SkipWithError("build");
    EstimateNormals(m.tree, 0.15f, Eigen::Vector3f(2.5f, 0, 0), m.scratch.indices, m.normals);
    benchmark::DoNotOptimize(m.normals.data());
  }
  state.counters["points"] = static_cast<double>(m.points.size());
}
BENCHMARK(Normals)->Name("features/kdtree_build_plus_normals_9600")->Unit(benchmark::kMillisecond);

// SHOT (frame + descriptor, radius 0.3 m) at 512 points spread over the submap (the capacity
// of keypoints per submap in the default configuration).
void Shot512(benchmark::State& state) {
  Submap m;
  std::vector<ShotDescriptor> out(512);
  for (auto _ : state) {
    for (std::size_t k = 0; k < 512; ++k) {
      const Eigen::Vector3f& c = m.points[k * 18];
      LocalFrame f;
      benchmark::DoNotOptimize(
          ComputeShotAndFrame(m.tree, m.normals, c, 0.3f, m.scratch, f, out[k]));
    }
  }
}
BENCHMARK(Shot512)->Name("features/shot_512_points")->Unit(benchmark::kMillisecond);

// Harris3D (radius 0.3 m, threshold 1e-4, non-max suppression and refinement) on the submap.
void Harris(benchmark::State& state) {
  Submap m;
  std::vector<float> responses(m.points.size());
  std::vector<std::byte> memory(m.points.size() * sizeof(Keypoint) + 64);
  alloc::Arena arena(memory);
  alloc::FixedVector<Keypoint> keypoints;
  if (!keypoints.Init(arena, m.points.size()).ok()) return state.SkipWithError("set-up");
  HarrisOptions o;
  o.radius = 0.3f;
  o.threshold = 1e-4f;
  std::size_t n = 0;
  for (auto _ : state)
    n = HarrisKeypoints(m.tree, m.normals, o, m.scratch.indices, responses, keypoints);
  state.counters["keypoints"] = static_cast<double>(n);
}
BENCHMARK(Harris)->Name("features/harris_9600")->Unit(benchmark::kMillisecond);

// Point-to-plane ICP between two overlapping submaps (the second shifted 1 m along the track and
// seeded 5 cm off).
void IcpPointToPlane(benchmark::State& state) {
  Submap target;
  const std::vector<Eigen::Vector3f> source = SubmapCloud(1.0f, 2);
  registration::IcpOptions o;
  o.method = registration::IcpOptions::Method::kPointToPlane;
  o.max_correspondence_m = 0.3f;
  registration::Mat4 guess = registration::Mat4::Identity();
  guess(0, 3) = 0.05;
  int iterations = 0;
  for (auto _ : state) {
    const auto r = registration::Align(source, target.tree, target.normals, guess, o);
    iterations = r.ok() ? r->iterations : -1;
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(IcpPointToPlane)->Name("features/icp_point_to_plane_9600")->Unit(benchmark::kMillisecond);

// Word assignment of 512 SHOT descriptors to 50 words, and a GloSSy insertion at 200 submaps.
void WordsAndGlossy(benchmark::State& state) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 0.1f);
  std::vector<float> training(2000 * kShotSize);
  for (float& v : training) v = u(rng);
  const auto vocab = saliency::Vocabulary::Build(training, kShotSize, 50, 1, 10);
  std::vector<float> descriptors(512 * kShotSize);
  for (float& v : descriptors) v = u(rng);
  std::vector<std::byte> memory(saliency::GlossyIndex::RequiredBytes(1000, 50));
  alloc::Arena arena(memory);
  saliency::GlossyIndex index;
  if (!vocab.ok() || !index.Init(arena, 1000, 50).ok()) {
    state.SkipWithError("set-up");
    return;
  }
  std::vector<std::uint32_t> words;
  for (int s = 0; s < 200; ++s) {
    words.clear();
    for (int k = 0; k < 20; ++k) words.push_back(static_cast<std::uint32_t>(rng() % 50));
    (void)index.AddSubmap(words);
  }
  saliency::Candidate top[3];
  for (auto _ : state) {
    words.clear();
    for (std::size_t k = 0; k < 512; ++k) {
      words.push_back(
          vocab->Assign(std::span<const float>(descriptors).subspan(k * kShotSize, kShotSize)));
    }
    if (!index.AddSubmap(words).ok()) {
      state.SkipWithError("capacity");
      return;
    }
    benchmark::DoNotOptimize(index.TopCandidates(2, top));
  }
}
BENCHMARK(WordsAndGlossy)
    ->Name("features/words_512_plus_glossy_update")
    ->Iterations(500)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace glossy::features
