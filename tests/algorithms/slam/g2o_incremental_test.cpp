// SPDX-License-Identifier: MIT
// Slow (system-labelled): sphere2500 fed pose by pose to the incremental solver.
#include <gtest/gtest.h>

#include <unordered_map>

#include "shared_data.hpp"
#include "slam/g2o_io.hpp"
#include "slam/solver.hpp"
#include "slam_fixture.hpp"

namespace glossy::slam {
namespace {

// Feeds a g2o graph pose by pose to the incremental solver; each new pose starts from the
// previous estimate composed with its odometry edge, as online. Returns the final χ².
using testing::SolveFile;

double FeedIncrementally(const G2oGraph& g2o, std::size_t batch_interval, std::size_t* batches) {
  // Appending poses to the order makes more fill than the batch ordering that CapacitiesFor
  // sizes by default: bound it at 40 blocks per vertex.
  const G2oCapacities cap = CapacitiesFor(g2o, 40 * g2o.vertices.size() + 64);
  testing::Problem p(cap.variables, cap.factors, cap.factor_blocks);
  PoseGraph& graph = p.graph;
  PoseGraphSolver& solver = p.solver;
  std::unordered_map<std::uint64_t, std::uint32_t> var;
  std::vector<std::vector<const G2oGraph::Edge*>> edges_to(g2o.vertices.size());
  for (std::size_t i = 0; i < g2o.vertices.size(); ++i)
    var[g2o.vertices[i].id] = static_cast<std::uint32_t>(i);
  for (const G2oGraph::Edge& e : g2o.edges) {
    edges_to[std::max(var[e.from], var[e.to])].push_back(&e);
  }
  IncrementalOptions o;
  o.batch_interval = batch_interval;
  o.relinearize_threshold = 1e-2;  // iSAM2's default is 0.1; 1e-2 keeps χ² within 1e-7 here
  *batches = 0;
  for (std::uint32_t v = 0; v < g2o.vertices.size(); ++v) {
    Pose3 guess = g2o.vertices[v].pose;
    for (const G2oGraph::Edge* e : edges_to[v]) {
      if (var[e->from] + 1 == v && var[e->to] == v) guess = graph.value(v - 1) * e->measured;
    }
    EXPECT_TRUE(graph.AddVariable(guess, v == 0).ok());
    for (const G2oGraph::Edge* e : edges_to[v]) {
      EXPECT_TRUE(
          graph.AddFactor(*MakeBetween(var[e->from], var[e->to], e->measured, e->information))
              .ok());
    }
    if (v == 0) continue;  // one fixed vertex: nothing to solve yet
    const Result<UpdateSummary> u = solver.Update(graph, o);
    EXPECT_TRUE(u.ok()) << "vertex " << v << ": " << u.status().message();
    if (!u.ok()) return -1;
    if (u->reordered) ++*batches;
  }
  return graph.Chi2();
}

TEST(G2oReference, Sphere2500IncrementalEqualsBatch) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "posegraphs/sphere2500.g2o");
  const Result<G2oGraph> g2o = ReadG2o(path);
  ASSERT_TRUE(g2o.ok());
  const double batch = SolveFile(path).final_chi2;
  // Reordering every 97 updates; the last of the 2499 updates are incremental (2499 = 25·97 + 74).
  std::size_t batches = 0;
  const double incremental = FeedIncrementally(*g2o, 97, &batches);
  EXPECT_NEAR(incremental, batch, 1e-6 * batch) << batches << " batch steps";
  EXPECT_GT(batches, 0u);
}

}  // namespace
}  // namespace glossy::slam
