// SPDX-License-Identifier: MIT
// Loop closures (ARCHITECTURE.md §4.6, docs/loop-closures.md): for a newly closed submap, the
// past submaps (not the previous one) whose predicted overlap with it is large enough, gated by
// the Mahalanobis distance of the predicted relative pose under the joint marginal; ICP
// point-to-plane seeded by the prediction; acceptance only when ICP converged, is not
// degenerate, has enough inliers and a small RMSE, and agrees with the prediction within a χ²
// gate. An accepted match becomes an XYH loop-closure factor with Γ from ICP's information,
// never tighter than a documented floor. Every attempt is reported with its numbers and, when
// rejected, the reason. All storage from an arena; nothing allocates after Init.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"
#include "features/cloud_bundle.hpp"
#include "geometry/se3.hpp"
#include "registration/icp.hpp"
#include "slam/factors.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"

namespace glossy::mission {

/// Settings (loop_closure.* of the configuration).
struct LoopClosureOptions {
  std::size_t max_candidates = 3;      ///< ICP attempts per closed submap at most.
  double min_predicted_overlap = 0.3;  ///< Fraction of the new submap's cells a candidate shares.
  double mahalanobis_gate = 11.34;     ///< χ² (3 DoF, 99 %) of the predicted relative pose.
  double overlap_cell_m = 0.5;         ///< Cell of the coarse occupancy used for overlap.
  registration::IcpOptions icp;        ///< Point-to-plane, seeded by the prediction.
  std::size_t min_inliers = 200;
  double min_inlier_ratio = 0.3;
  double max_rmse_m = 0.08;
  double consistency_gate = 11.34;  ///< χ² (3 DoF) of ICP's XYH against the prediction.
  slam::Vec3 covariance_floor_xyh{1e-4, 1e-4, 3e-6};  ///< Γ ≥ diag(floor).
  float normal_radius_m = 0.3f;                       ///< Target normals for point-to-plane.
  /// Γ gains drift_xyh × (ū_c + ū_q) after the floor, ū the mean |time from the base scan| of
  /// a cloud's overlapping points in submap durations: dead reckoning drifts inside a submap
  /// like a random walk of variance Ψ per submap, and no rigid fit removes that distortion
  /// (loop_closure.drift_scale × Ψ; docs/loop-closures.md §9–11).
  slam::Vec3 drift_xyh = slam::Vec3::Zero();
  /// Loop-closure factors this closer may add in all (capacities.max_loop_closures), so that
  /// closures never take the factor capacity the odometry of later submaps needs.
  std::size_t max_loop_closures = std::numeric_limits<std::size_t>::max();
};

/// The options from the configuration (loop_closure.*).
[[nodiscard]] LoopClosureOptions LoopClosureOptionsFromConfig(const config::Config& c);

/// Why an attempt was not accepted.
enum class LoopRejection : std::uint8_t {
  kNone = 0,      ///< Accepted.
  kOverlap,       ///< Predicted overlap below min_predicted_overlap (not attempted).
  kMahalanobis,   ///< Relative pose outside the gate (not attempted).
  kNotConverged,  ///< ICP did not converge.
  kDegenerate,    ///< ICP's Hessian leaves a direction unconstrained.
  kFewInliers,    ///< Fewer inliers than min_inliers or min_inlier_ratio.
  kRmse,          ///< RMSE above max_rmse_m.
  kInconsistent,  ///< ICP's result disagrees with the prediction (χ² gate).
  kCapacity,      ///< No room for the factor (capacities.max_loop_closures or max_factors).
};
inline constexpr int kLoopRejectionCount = 9;
/// "accepted", "overlap", "mahalanobis", "not_converged", "degenerate", "few_inliers", "rmse",
/// "inconsistent", "capacity".
[[nodiscard]] std::string_view LoopRejectionName(LoopRejection r) noexcept;

/// One attempt (a candidate that passed overlap and gate, ICP run) with all its numbers.
struct LoopAttempt {
  std::uint32_t query = 0;      ///< The new submap (variable index = submap index).
  std::uint32_t candidate = 0;  ///< The past submap.
  double predicted_overlap = 0;
  /// The gate's χ²: squared Mahalanobis distance, under Σ_pred, of the smallest relative-pose
  /// error that moves the query by its own horizontal radius (docs/loop-closures.md §2).
  double mahalanobis = 0;
  slam::Vec3 predicted_xyh = slam::Vec3::Zero();  ///< L(x_candidate, x_query) predicted.
  slam::Vec3 measured_xyh = slam::Vec3::Zero();   ///< From ICP.
  slam::Mat3 covariance = slam::Mat3::Zero();     ///< Γ (after the floor).
  /// rmse_m, inlier_ratio and inliers of ICP's first stage (the configured reach); degeneracy
  /// IcpResult::solved_ratio (x, y and heading against all six motions), the smaller of both
  /// stages; consistency_chi2 of measured − predicted.
  double rmse_m = 0, inlier_ratio = 0, degeneracy = 0, consistency_chi2 = 0;
  /// λ_min / λ_max of ICP's degeneracy Hessian restricted to x, y and heading (z, roll and
  /// pitch held, as the absolute ZPR factors hold them), heading in metres at the target's
  /// radius; the smaller of both stages. What the XYH loop factor depends on.
  double degeneracy_xyh = 0;
  /// ū of the overlap in each cloud: mean |scan − base scan| / scans of the matched points;
  /// NaN (null in events.jsonl) when not computed: no Γ (a degenerate or non-invertible match).
  double drift_u_candidate = std::numeric_limits<double>::quiet_NaN();
  double drift_u_query = std::numeric_limits<double>::quiet_NaN();
  std::size_t inliers = 0;
  int iterations = 0;
  bool converged = false;
  /// ICP held one of x, y, heading (IcpResult::held; loop_closure.partial_closures): the match
  /// measures the other two, and Γ has no information along the held one.
  bool partial = false;
  bool accepted = false;
  LoopRejection reason = LoopRejection::kNone;
};

/// A past or new submap as the loop closer sees it.
struct SubmapCloud {
  std::span<const Eigen::Vector3f> points;              ///< Returns in the submap's base frame.
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();  ///< Mean sonar origin, base frame.
  /// points.size() after each scan (submap::Submap::scan_ends) and the base scan: where in
  /// time each point was seen relative to the base, for the drift term of Γ. Empty: no term.
  std::span<const std::uint32_t> scan_ends;
  std::uint32_t anchor_scan = 0;
};

/// Counters by reason, all time.
struct LoopClosureStats {
  std::uint64_t candidates_considered = 0;
  std::uint64_t attempted = 0;  ///< ICP runs.
  std::uint64_t accepted = 0;
  std::array<std::uint64_t, kLoopRejectionCount> by_reason{};
};

/// Finds and validates loop closures for each new submap.
class LoopCloser {
 public:
  /// Arena bytes Init needs for submaps of up to `max_points` points, `max_submaps` submaps.
  static std::size_t RequiredBytes(const LoopClosureOptions& o, std::size_t max_points,
                                   std::size_t max_submaps) noexcept;
  [[nodiscard]] Status Init(alloc::Arena& arena, const LoopClosureOptions& o,
                            std::size_t max_points, std::size_t max_submaps);

  /// Registers submap `index` (0, 1, 2, … in order) so it can be a candidate later: keeps its
  /// coarse occupancy (for overlap) in the arena. Its points must stay valid (the caller's
  /// submap store keeps them).
  [[nodiscard]] Status AddSubmap(std::uint32_t index, const SubmapCloud& cloud);

  /// For submap `query` (already a variable of `graph`, the solver factorised with it, i.e.
  /// after the odometry update): considers every past submap except query − 1, predicts the
  /// relative pose from the graph's current values and the solver's joint marginal, runs ICP on
  /// the best `max_candidates` by predicted overlap that pass the gate, and appends a kLoopXYH
  /// factor to `graph` for each accepted one. `clouds[i]` is submap i (i ≤ query). Calls
  /// `on_attempt` for every attempt (accepted or not); candidates rejected before ICP only count
  /// in the stats. Returns the number of factors added.
  template <class OnAttempt>
  Result<std::size_t> Close(std::uint32_t query, std::span<const SubmapCloud> clouds,
                            slam::PoseGraph& graph, slam::PoseGraphSolver& solver,
                            OnAttempt&& on_attempt);

  [[nodiscard]] const LoopClosureStats& Stats() const noexcept { return stats_; }
  /// Counts `n` closures Close accepted as refused for capacity instead (their factors were
  /// taken out of the graph again: the solver could not hold them).
  void RefuseAccepted(std::size_t n) noexcept;

 private:
  struct Scored {
    std::uint32_t submap = 0;
    double overlap = 0;
    double mahalanobis = 0;                      // the gate's statistic
    slam::Vec3 predicted = slam::Vec3::Zero();   // L(x_c, x_q) at the graph's values
    slam::Mat3 covariance = slam::Mat3::Zero();  // Σ_pred = J Σ_joint Jᵀ
  };
  // One occupied coarse cell of the query: its key and the mean of its points (query frame).
  struct QueryCell {
    std::uint32_t key = 0;
    std::uint32_t count = 0;
    double x = 0, y = 0, z = 0;
  };
  // One attempt at (query, candidate) after the gates: ICP and validation. Non-template part.
  Result<LoopAttempt> Attempt(std::uint32_t query, const Scored& candidate,
                              std::span<const SubmapCloud> clouds, slam::PoseGraph& graph);
  // ū of both clouds over the query points within `reach` of the candidate after `T_cq`.
  void OverlapTimes(const SubmapCloud& candidate, const SubmapCloud& query,
                    const geometry::Pose3& T_cq, float reach, LoopAttempt& a) const;
  // Candidates of `query` that pass overlap and gate, best overlap first, into candidates_.
  Status Select(std::uint32_t query, std::span<const SubmapCloud> clouds,
                const slam::PoseGraph& graph, slam::PoseGraphSolver& solver);
  // The query's occupied cells with the centroids of their points, into query_cells_.
  Status BuildQueryCells(std::span<const Eigen::Vector3f> points);
  // Fraction of query_cells_ whose centroid, moved by T_cq into c's frame, lies in a cell of c.
  [[nodiscard]] double Overlap(std::uint32_t c, const geometry::Pose3& T_cq) const;
  // Σ_pred of L(x_c, x_q) from the solver's joint marginal (zero blocks for fixed variables).
  Status PredictedCovariance(std::uint32_t c, std::uint32_t q, const slam::PoseGraph& graph,
                             slam::PoseGraphSolver& solver, slam::Vec3* predicted,
                             slam::Mat3* covariance);
  // The query's horizontal point moments for the gate (world axes), once per Close.
  void PrepareGate(std::span<const Eigen::Vector3f> points, const geometry::Pose3& x_q);
  // The gate's statistic for candidate pose x_c and Σ_pred (docs/loop-closures.md).
  [[nodiscard]] double GateStatistic(const geometry::Pose3& x_c,
                                     const slam::Mat3& covariance) const;
  static constexpr double kUnboundedGate = 1e12;  // the statistic of a certain prediction

  LoopClosureOptions options_;
  LoopClosureStats stats_;
  features::CloudBundle target_;  // the candidate's tree and normals
  alloc::FixedVector<Scored> candidates_;
  // Coarse occupancy per submap from the arena: sorted unique cell keys, cells_per_submap_
  // slots each (a submap cannot occupy more cells than it has points).
  std::span<std::uint32_t> cells_;
  std::span<std::uint32_t> cell_count_;
  std::span<std::uint64_t> sort_scratch_;  // (key << 32 | point) of the query, sorted
  std::span<QueryCell> query_cells_;
  std::size_t num_query_cells_ = 0;
  double gate_mean_x_ = 0, gate_mean_y_ = 0;  // mean horizontal offset ō of the query's points
  double gate_mean_sq_ = 0;                   // mean |o|²
  double gate_radius_sq_ = 0;                 // ρ²: mean |o − ō|²
  std::size_t cells_per_submap_ = 0;
  std::size_t max_submaps_ = 0;
  std::size_t max_points_ = 0;
  std::uint32_t num_added_ = 0;
  bool initialized_ = false;
};

template <class OnAttempt>
Result<std::size_t> LoopCloser::Close(std::uint32_t query, std::span<const SubmapCloud> clouds,
                                      slam::PoseGraph& graph, slam::PoseGraphSolver& solver,
                                      OnAttempt&& on_attempt) {
  GLOSSY_RETURN_IF_ERROR(Select(query, clouds, graph, solver));
  std::size_t added = 0;
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    Result<LoopAttempt> a = Attempt(query, candidates_[i], clouds, graph);
    if (!a.ok()) return a.status();
    if (a->accepted) ++added;
    on_attempt(*a);
  }
  return added;
}

}  // namespace glossy::mission
