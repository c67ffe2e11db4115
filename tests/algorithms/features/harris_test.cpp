// SPDX-License-Identifier: MIT
#include "features/harris.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "features/cloud_bundle.hpp"
#include "no_allocation.hpp"

namespace glossy::features {
namespace {

// A cube corner at (1, 1, 1): three faces x = 1, y = 1, z = 1 of side 1, sampled on a grid.
std::vector<Eigen::Vector3f> Corner() {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 20; ++j) {
      const float a = 0.05f * static_cast<float>(i), b = 0.05f * static_cast<float>(j);
      pts.emplace_back(1.0f, a, b);
      if (i < 20) pts.emplace_back(a, 1.0f, b);
      if (i < 20 && j < 20) pts.emplace_back(a, b, 1.0f);
    }
  }
  return pts;
}

struct Cloud {
  explicit Cloud(std::vector<Eigen::Vector3f> p)
      : pts(std::move(p)),
        // The raw functions on storage of their own, sized as the bundle that holds them.
        memory(CloudBundle::RequiredBytes(pts.size(), 64)),
        arena(memory) {
    EXPECT_TRUE(tree.Init(arena, pts.size()).ok());
    EXPECT_TRUE(tree.Build(pts).ok());
    EXPECT_TRUE(scratch.Init(arena, pts.size()).ok());
    EXPECT_TRUE(keypoints.Init(arena, 64).ok());
    normals.resize(pts.size());
    responses.resize(pts.size());
    EstimateNormals(tree, 0.08f, Eigen::Vector3f(0, 0, 0), scratch, normals);
  }
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  KdTree tree;
  alloc::FixedVector<std::uint32_t> scratch;
  alloc::FixedVector<Keypoint> keypoints;
  std::vector<Normal> normals;
  std::vector<float> responses;
};

TEST(Harris, ResponseFormulasOnThreeOrthogonalNormals) {
  // Three points with normals x, y and z: M = I/3, det = 1/27, tr = 1, λ_min = 1/3.
  Cloud c({{0, 0, 0}, {0.01f, 0, 0}, {0, 0.01f, 0}});
  c.normals = {{Eigen::Vector3f::UnitX(), 0.1f, true},
               {Eigen::Vector3f::UnitY(), 0.2f, true},
               {Eigen::Vector3f::UnitZ(), 0.3f, true}};
  const std::pair<HarrisMethod, float> expected[] = {{HarrisMethod::kHarris, 1.0f / 27},
                                                     {HarrisMethod::kNoble, 1.0f / 27},
                                                     {HarrisMethod::kLowe, 1.0f / 27},
                                                     {HarrisMethod::kTomasi, 1.0f / 3},
                                                     {HarrisMethod::kCurvature, 0.1f}};
  for (const auto& [method, value] : expected) {
    HarrisOptions o;
    o.radius = 0.1f;
    o.method = method;
    HarrisResponses(c.tree, c.normals, o, c.scratch, c.responses);
    EXPECT_NEAR(c.responses[0], value, 1e-6f) << static_cast<int>(method);
  }
}

TEST(Harris, APlaneHasNoResponseAndACornerIsFoundAndRefined) {
  Cloud c(Corner());
  HarrisOptions o;
  o.radius = 0.15f;
  o.threshold = 1e-4f;
  const std::size_t n = HarrisKeypoints(c.tree, c.normals, o, c.scratch, c.responses, c.keypoints);
  ASSERT_GE(n, 1u);
  // The strongest keypoint is at the corner; refinement puts it on the planes' intersection.
  const Keypoint* best = &c.keypoints[0];
  for (const Keypoint& k : c.keypoints) best = k.response > best->response ? &k : best;
  EXPECT_LT((best->position - Eigen::Vector3f(1, 1, 1)).norm(), 0.01f)
      << best->position.transpose();
  // Deep inside a face the response is ~0 (all normals equal).
  for (std::size_t i = 0; i < c.pts.size(); ++i) {
    if ((c.pts[i] - Eigen::Vector3f(0.5f, 0.5f, 1.0f)).norm() < 0.01f) {
      EXPECT_NEAR(c.responses[i], 0.0f, 1e-5f);
    }
  }
  // Without suppression, more points pass the threshold; with it, no keypoint has a stronger
  // neighbour.
  HarrisOptions all = o;
  all.non_max_suppression = false;
  all.refine = false;
  alloc::InlineVector<Keypoint, 2000> many;
  EXPECT_GT(HarrisKeypoints(c.tree, c.normals, all, c.scratch, c.responses, many), n);
}

TEST(Harris, AFullCapacityKeepsTheStrongestInIndexOrder) {
  Cloud c(Corner());
  HarrisOptions o;
  o.radius = 0.15f;
  o.non_max_suppression = false;
  o.refine = false;
  alloc::InlineVector<Keypoint, 2000> all;
  const std::size_t n = HarrisKeypoints(c.tree, c.normals, o, c.scratch, c.responses, all);
  ASSERT_GT(n, 20u);
  ASSERT_EQ(all.size(), n);
  // Brute force: the 10 strongest of all (ties broken by index, as a stable order would).
  std::vector<Keypoint> sorted(all.begin(), all.end());
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const Keypoint& a, const Keypoint& b) { return a.response > b.response; });
  const float tenth = sorted[9].response;
  alloc::InlineVector<Keypoint, 10> few;
  EXPECT_EQ(HarrisKeypoints(c.tree, c.normals, o, c.scratch, c.responses, few), n);
  ASSERT_EQ(few.size(), 10u);
  EXPECT_EQ(few.Stats().overflows, n - 10);
  for (std::size_t i = 0; i < few.size(); ++i) {
    EXPECT_GE(few[i].response, tenth) << i;
    if (i > 0) {
      EXPECT_LT(few[i - 1].index, few[i].index);
    }
  }
  // Every keypoint stronger than the tenth is kept.
  for (const Keypoint& k : sorted) {
    if (!(k.response > tenth)) break;
    const bool kept =
        std::any_of(few.begin(), few.end(), [&](const Keypoint& f) { return f.index == k.index; });
    EXPECT_TRUE(kept) << k.index;
  }
}

TEST(Harris, KeypointsDoNotAllocate) {
  Cloud c(Corner());
  HarrisOptions o;
  o.radius = 0.15f;
  glossy::testing::ScopedNoAllocation guard("harris");
  HarrisKeypoints(c.tree, c.normals, o, c.scratch, c.responses, c.keypoints);
}

}  // namespace
}  // namespace glossy::features
