// SPDX-License-Identifier: MIT
// Hostile inputs of issue 17: memory sized from the input, non-finite values refused,
// unanchored vertices named.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "shared_data.hpp"
#include "slam/g2o_io.hpp"
#include "slam/solver.hpp"
#include "slam_fixture.hpp"

namespace glossy::slam {
namespace {

using testing::Problem;

Mat6 Information(double scale) { return scale * Mat6::Identity(); }

// A g2o graph: a chain of `n` vertices (ids from `first_id`) one metre apart.
G2oGraph Chain(std::size_t n, std::uint64_t first_id = 0, double information = 1) {
  G2oGraph g;
  for (std::size_t i = 0; i < n; ++i) {
    g.vertices.push_back(
        {first_id + i, Pose3{Mat3::Identity(), Vec3(static_cast<double>(i), 0, 0)}});
  }
  for (std::size_t i = 1; i < n; ++i) {
    G2oGraph::Edge e;
    e.from = first_id + i - 1;
    e.to = first_id + i;
    e.measured = Pose3{geometry::FromEulerZYX(0.05, 0, 0), Vec3(1.0, 0.1, 0)};
    e.information = Information(information);
    g.edges.push_back(e);
  }
  return g;
}

// A graph and a batch-mode solver sized by CapacitiesFor, as `glossy posegraph` does.
struct Sized {
  explicit Sized(const G2oGraph& g2o) {
    cap = CapacitiesFor(g2o);
    const PoseGraphSolver::Capacities sc{cap.variables, cap.factors, cap.factor_blocks};
    memory.resize(PoseGraph::RequiredBytes(cap.variables, cap.factors) +
                  PoseGraphSolver::RequiredBytes(sc, PoseGraphSolver::Mode::kBatch));
    arena.Init(memory);
    EXPECT_TRUE(graph.Init(arena, cap.variables, cap.factors).ok());
    EXPECT_TRUE(solver.Init(arena, sc, PoseGraphSolver::Mode::kBatch).ok());
    EXPECT_TRUE(BuildPoseGraph(g2o, true, graph).ok());
    for (const G2oGraph::Vertex& v : g2o.vertices) ids.push_back(v.id);
    solver.SetVariableNames(ids);
  }
  G2oCapacities cap;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  PoseGraph graph;
  PoseGraphSolver solver;
  std::vector<std::uint64_t> ids;
};

// --- Memory without a bound ---------------------------------------------------------------

TEST(PoseGraphMemory, CapacitiesAreTheExactFillOfTheSolver) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 8; ++trial) {
    G2oGraph g = Chain(60 + 10 * static_cast<std::size_t>(trial));
    std::uniform_int_distribution<std::size_t> pick(0, g.vertices.size() - 1);
    for (int k = 0; k < 10 + 5 * trial; ++k) {
      G2oGraph::Edge e = g.edges.front();
      e.from = pick(rng);
      e.to = pick(rng);
      if (e.from != e.to) g.edges.push_back(e);
    }
    if (trial % 2 == 1) g.fixed.push_back(g.vertices[g.vertices.size() / 2].id);
    Sized s(g);
    const Result<SolveSummary> r = s.solver.Optimize(s.graph, {});
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_EQ(r->factor_blocks, s.cap.factor_blocks) << "trial " << trial;
  }
}

TEST(PoseGraphMemory, SolverBytesGrowLinearlyWithAChain) {
  // The old bound was 40 factor blocks per vertex (53 KB per vertex) plus an n²/8 bitmap.
  const G2oGraph g = Chain(20000);
  const G2oCapacities cap = CapacitiesFor(g);
  EXPECT_EQ(cap.factor_blocks, 19999u - 1) << "a chain without its fixed first vertex";
  const PoseGraphSolver::Capacities sc{cap.variables, cap.factors, cap.factor_blocks};
  const std::size_t bytes = PoseGraph::RequiredBytes(cap.variables, cap.factors) +
                            PoseGraphSolver::RequiredBytes(sc, PoseGraphSolver::Mode::kBatch);
  EXPECT_LT(bytes, 3500 * cap.variables);
  EXPECT_LT(PoseGraphSolver::RequiredBytes(sc, PoseGraphSolver::Mode::kBatch),
            PoseGraphSolver::RequiredBytes(sc));
}

TEST(PoseGraphMemory, BatchModeRefusesIncrementalUpdates) {
  Sized s(Chain(5));
  const Result<UpdateSummary> u = s.solver.Update(s.graph, {});
  EXPECT_EQ(u.status().code(), ErrorCode::kFailedPrecondition) << u.status().message();
}

TEST(PoseGraphMemory, SharedBenchmarksAreSizedExactly) {
  GLOSSY_REQUIRE_SHARED_DATA(dir, "posegraphs");
  for (const char* name : {"sphere2500.g2o", "parking-garage.g2o", "smallGrid3D.g2o"}) {
    const Result<G2oGraph> g = ReadG2o(dir + "/" + name);
    ASSERT_TRUE(g.ok()) << g.status().message();
    Sized s(*g);
    const Result<SolveSummary> r = s.solver.Optimize(s.graph, {});
    ASSERT_TRUE(r.ok()) << name << ": " << r.status().message();
    EXPECT_EQ(r->factor_blocks, s.cap.factor_blocks) << name;
  }
}

// --- Garbage accepted ---------------------------------------------------------------------

bool AllFinite(const PoseGraph& g) {
  for (std::uint32_t v = 0; v < g.num_variables(); ++v) {
    if (!g.value(v).t.allFinite() || !g.value(v).R.allFinite()) return false;
  }
  return true;
}

TEST(PoseGraphNonFinite, AVertexAt1e154IsAnErrorNotANaNOptimum) {
  G2oGraph g = Chain(4, 0);
  g.vertices[2].pose.t.x() = 1e154;  // each term is finite, their sum overflows
  for (const auto method :
       {SolverOptions::Method::kGaussNewton, SolverOptions::Method::kLevenbergMarquardt}) {
    Sized s(g);
    SolverOptions o;
    o.method = method;
    const Result<SolveSummary> r = s.solver.Optimize(s.graph, o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), ErrorCode::kOutOfRange);
    EXPECT_NE(r.status().message().find("chi2 at the initial values is inf"), std::string::npos)
        << r.status().message();
    EXPECT_NE(r.status().message().find("vertex 2"), std::string::npos) << r.status().message();
    EXPECT_TRUE(AllFinite(s.graph));
    EXPECT_EQ(s.graph.value(2).t.x(), 1e154) << "a failed solve leaves the values";
  }
}

TEST(PoseGraphNonFinite, AnInformationOf1e150IsRefusedByChordalInitialisation) {
  G2oGraph g = Chain(4, 0, 1e150);
  Sized s(g);
  const Status st = s.solver.InitializeChordal(s.graph);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), ErrorCode::kOutOfRange);
  EXPECT_NE(st.message().find("between vertex 0 and vertex 1 are not finite"), std::string::npos)
      << st.message();
  EXPECT_TRUE(AllFinite(s.graph));
}

TEST(PoseGraphNonFinite, ANonFiniteInitialValueIsNamed) {
  Sized s(Chain(4, 100));
  s.graph.set_value(3, Pose3{Mat3::Identity(), Vec3(NAN, 0, 0)});
  const Result<SolveSummary> r = s.solver.Optimize(s.graph, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("value of vertex 103 is not finite"), std::string::npos)
      << r.status().message();
}

// --- Errors that mislead ------------------------------------------------------------------

TEST(PoseGraphAnchoring, AnUnconnectedVertexIsNamedBeforeFactorising) {
  G2oGraph g = Chain(3, 10);
  const G2oGraph second = Chain(3, 20);
  g.vertices.insert(g.vertices.end(), second.vertices.begin(), second.vertices.end());
  g.edges.insert(g.edges.end(), second.edges.begin(), second.edges.end());
  for (const auto method :
       {SolverOptions::Method::kGaussNewton, SolverOptions::Method::kLevenbergMarquardt}) {
    Sized s(g);
    SolverOptions o;
    o.method = method;
    const Result<SolveSummary> r = s.solver.Optimize(s.graph, o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), ErrorCode::kFailedPrecondition);
    EXPECT_NE(r.status().message().find("vertex 20 is not connected through factors"),
              std::string::npos)
        << r.status().message();
    EXPECT_NE(r.status().message().find("3 unanchored"), std::string::npos) << r.status().message();
  }
  // Fixing one vertex of the second chain anchors it.
  g.fixed.push_back(21);
  Sized s(g);
  const Result<SolveSummary> r = s.solver.Optimize(s.graph, {});
  EXPECT_TRUE(r.ok()) << r.status().message();
}

TEST(PoseGraphAnchoring, APriorAnchorsAndUnnamedVariablesAreNumbered) {
  Problem p(4, 4);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  const Pose3 step{Mat3::Identity(), Vec3(1, 0, 0)};
  ASSERT_TRUE(p.graph.AddFactor(*MakeBetween(0, 1, step, Mat6::Identity())).ok());
  ASSERT_TRUE(p.graph.AddFactor(*MakeBetween(2, 3, step, Mat6::Identity())).ok());
  ASSERT_TRUE(p.graph.AddFactor(*MakePrior(1, Pose3::Identity(), Vec6::Ones())).ok());
  Result<SolveSummary> r = p.solver.Optimize(p.graph, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("variable 2 is not connected"), std::string::npos)
      << r.status().message();
  // Incremental updates check the same.
  const Result<UpdateSummary> u = p.solver.Update(p.graph, {});
  ASSERT_FALSE(u.ok());
  EXPECT_NE(u.status().message().find("variable 2 is not connected"), std::string::npos)
      << u.status().message();
  ASSERT_TRUE(p.graph.AddFactor(*MakePrior(3, Pose3::Identity(), Vec6::Ones())).ok());
  r = p.solver.Optimize(p.graph, {});
  EXPECT_TRUE(r.ok()) << r.status().message();
}

}  // namespace
}  // namespace glossy::slam
