// SPDX-License-Identifier: MIT
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "slam/g2o_io.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"

namespace glossy::slam::testing {

/// A pose graph and solver with their own arena, sized for a test.
struct Problem {
  Problem(std::size_t vars, std::size_t factors, std::size_t blocks = 0) {
    if (blocks == 0) blocks = vars * vars / 2 + 16;
    PoseGraphSolver::Capacities cap{vars, factors, blocks};
    memory.resize(PoseGraph::RequiredBytes(vars, factors) + PoseGraphSolver::RequiredBytes(cap));
    arena.Init(memory);
    EXPECT_TRUE(graph.Init(arena, vars, factors).ok());
    const Status s = solver.Init(arena, cap);
    EXPECT_TRUE(s.ok()) << s.message();
  }
  std::vector<std::byte> memory;
  alloc::Arena arena;
  PoseGraph graph;
  PoseGraphSolver solver;
};

/// The dense information matrix JᵀJ of all factors at the graph's values, over the free
/// variables in variable order (6 per variable).
inline Eigen::MatrixXd DenseInformation(const PoseGraph& g) {
  std::vector<int> col(g.num_variables(), -1);
  int n = 0;
  for (std::uint32_t v = 0; v < g.num_variables(); ++v) {
    if (!g.fixed(v)) col[v] = 6 * n++;
  }
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6 * n, 6 * n);
  for (const Factor& f : g.factors()) {
    Linearization l;
    Linearize(f, g.value(f.a), g.value(f.b), &l);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, 6 * n);
    if (col[f.a] >= 0) J.middleCols(col[f.a], 6) += l.J_a;
    if (!IsUnary(f.type) && col[f.b] >= 0) J.middleCols(col[f.b], 6) += l.J_b;
    H += J.transpose() * J;
  }
  return H;
}

// Batch optimisation from the file's vertices with the first pose fixed, as the reference
// optima in ../shared/data/README.md (GTSAM and Ceres agree on them).
struct Solved {
  double initial_chi2 = 0, final_chi2 = 0;
  double se_sync = 0;
};

inline Solved SolveFile(const std::string& path) {
  Solved out;
  const Result<G2oGraph> g2o = ReadG2o(path);
  EXPECT_TRUE(g2o.ok()) << g2o.status().message();
  if (!g2o.ok()) return out;
  const G2oCapacities cap = CapacitiesFor(*g2o);
  Problem p(cap.variables, cap.factors, cap.factor_blocks);
  PoseGraph& graph = p.graph;
  EXPECT_TRUE(BuildPoseGraph(*g2o, true, graph).ok());
  const Result<SolveSummary> s = p.solver.Optimize(graph, {});
  EXPECT_TRUE(s.ok()) << s.status().message();
  if (!s.ok()) return out;
  out.initial_chi2 = s->initial_chi2;
  out.final_chi2 = s->final_chi2;
  std::vector<Pose3> poses;
  for (std::uint32_t v = 0; v < graph.num_variables(); ++v) poses.push_back(graph.value(v));
  out.se_sync = SeSyncObjective(*g2o, poses);
  return out;
}

}  // namespace glossy::slam::testing
