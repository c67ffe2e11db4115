// SPDX-License-Identifier: MIT
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <memory>
#include <vector>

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

}  // namespace glossy::slam::testing
