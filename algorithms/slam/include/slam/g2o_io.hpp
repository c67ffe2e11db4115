// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "alloc/status.hpp"
#include "slam/factors.hpp"
#include "slam/pose_graph.hpp"

namespace glossy::slam {

/// A 3D pose graph as read from a g2o file (VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX).
struct G2oGraph {
  struct Vertex {
    std::uint64_t id = 0;
    Pose3 pose;
  };
  struct Edge {
    std::uint64_t from = 0, to = 0;
    std::size_t line = 0;
    Pose3 measured;
    Mat6 information = Mat6::Zero();  ///< Translation block first, as in the file.
  };
  std::vector<Vertex> vertices;  ///< In file order.
  std::vector<Edge> edges;
  std::vector<std::uint64_t> fixed;  ///< Ids named by FIX lines.
};

/// Reads a g2o 3D pose graph. Errors name the file and line: malformed or short lines, unknown
/// tags, non-finite numbers, duplicate vertices, edges to missing vertices, information
/// matrices that are not positive definite.
[[nodiscard]] Result<G2oGraph> ReadG2o(const std::string& path);

/// Fills `graph` (empty) with the file's vertices (in file order) and edges as between-factors;
/// the first vertex and the FIX ones are fixed when `fix_first` is set (the usual gauge).
[[nodiscard]] Status BuildPoseGraph(const G2oGraph& g2o, bool fix_first, PoseGraph& graph);

/// Capacities of a PoseGraph and PoseGraphSolver able to hold `g2o` as BuildPoseGraph builds
/// it with the same `fix_first`. The factor's fill is `max_factor_blocks`, or with 0 exactly
/// what the solver's ordering gives (PoseGraphSolver::FactorBlocksFor).
struct G2oCapacities {
  std::size_t variables = 0, factors = 0, factor_blocks = 0;
};
[[nodiscard]] G2oCapacities CapacitiesFor(const G2oGraph& g2o, std::size_t max_factor_blocks = 0,
                                          bool fix_first = true);

/// Writes vertices (with the given poses, in the graph's vertex order) and edges in g2o form.
[[nodiscard]] Status WriteG2o(const std::string& path, const G2oGraph& graph,
                              const std::vector<Pose3>& poses);

/// The SE-Sync objective of Rosen et al. (IJRR 2019) for `poses` (in vertex order):
/// f = Σ κ‖R_j − R_i R̃_ij‖²_F + τ‖t_j − t_i − R_i t̃_ij‖², τ = 3/tr(I_t⁻¹), κ = 3/(2 tr(I_R⁻¹)).
[[nodiscard]] double SeSyncObjective(const G2oGraph& graph, const std::vector<Pose3>& poses);

}  // namespace glossy::slam
