// SPDX-License-Identifier: MIT
// Algorithm 1 (ARCHITECTURE.md §4.9, docs/policy.md) and the paper's baselines, one switch
// apart. After each closed submap: if U_r > 1 (and the method revisits), take the top-N GloSSy
// candidates (not the newest submaps, not one revisited or failed within a configurable number
// of submaps, not one the vehicle is already within reach of), build a revisit path for each
// along the cached RRT, U_k by virtual odometry along it normalised by max U_k, Gain_k along it
// normalised by max Gain_k, P_k = −(α·U_k − (1−α)·Gain_k), and fly the best; with no reachable
// candidate, or U_r ≤ 1, next-best-view. `random_revisit` takes a uniformly random reachable
// past submap (seeded); `no_revisit` and `dead_reckoning` only explore. Every decision carries
// all its terms. All storage from an arena; Decide allocates nothing of its own after Init (the
// planner's Plan, which it may call, allocates in FCL when a sample is blocked).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <random>
#include <span>
#include <string_view>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"
#include "geometry/se3.hpp"
#include "planning/collision.hpp"
#include "planning/nbv.hpp"
#include "saliency/glossy.hpp"
#include "slam/uncertainty.hpp"

namespace glossy::policy {

/// The paper's methods (policy.method).
using Method = config::PolicyMethod;

/// Settings (policy.*, planner.virtual_velocity_mps, slam.* for virtual odometry, hal.seed).
struct PolicyOptions {
  Method method = Method::kOurs;
  std::size_t revisit_candidates = 3;  ///< Table III N.
  double allowed_d_opt = 0.1;          ///< D(Σ_allow) of Eq. 5.
  double alpha = 0.6;                  ///< Eq. 6.
  std::size_t exclude_recent = 2;      ///< The newest submaps are never candidates.
  std::size_t cooldown_submaps = 5;    ///< Revisited or failed: skipped for so many submaps.
  double reached_m = 0.75;             ///< A sweep pose counts as reached this close …
  double reached_rad = 0.35;  ///< … in heading as well (a revisit ends at its sweep's end).
  slam::VirtualOdometryModel virtual_odometry;
  std::size_t max_submaps = 200;  ///< capacities.max_submaps.
  std::size_t max_path = 64;      ///< Waypoints of a path (hal::kMaxWaypoints).
  /// Poses of a whole revisit path before it is cut to max_path (capacities.rrt_max_nodes +
  /// kSweepPoses: a path along the cached tree has at most one pose per node, then the sweep).
  std::size_t max_revisit_path = 2003;
  std::uint64_t seed = 1;  ///< random_revisit's generator.
};

/// A submap's sweep, what the vehicle flew while it was built: its first and last scan poses in
/// its base frame (the base pose is between them). A revisit flies it again, first → base → last,
/// so that the submap built on the way back sees what the target saw (docs/policy.md).
struct Sweep {
  geometry::Pose3 first_in_base;
  geometry::Pose3 last_in_base;
};
/// Poses a revisit flies through at its end: the sweep's first, the base, the sweep's last.
inline constexpr std::size_t kSweepPoses = 3;

/// The options from the configuration.
[[nodiscard]] PolicyOptions PolicyOptionsFromConfig(const config::Config& c);

/// What the vehicle does next.
enum class Action : std::uint8_t {
  kExplore,   ///< Next-best-view: `path` is the best branch (root first).
  kRevisit,   ///< `path` leads to the chosen candidate's sweep and through it (or its base).
  kComplete,  ///< Exploration is complete (no branch worth planner.nbv_min_gain).
  kHold,      ///< No new path (the start pose is blocked in the map, or the back end is behind).
};
[[nodiscard]] std::string_view ActionName(Action a) noexcept;  ///< "explore", "revisit", …

/// One candidate of a decision, with every term of Eq. 6 and 7.
struct CandidateTerms {
  std::uint32_t submap = 0;
  double glossy_score = 0;  ///< S_s (random_revisit and a continued revisit: 0).
  bool reachable = false;   ///< A collision-free revisit path exists.
  double path_length_m = 0;
  std::size_t path_poses = 0;
  double u_k_raw = 0;   ///< D(Σ_k) / D(Σ_allow) at the path's end.
  double u_k = 0;       ///< Normalised by max U_k over the reachable candidates.
  double gain_raw = 0;  ///< Unknown voxels swept along the path.
  double gain_k = 0;    ///< Normalised by max Gain_k.
  double p_k = 0;       ///< −(α·U_k − (1−α)·Gain_k).
  bool chosen = false;
};

/// Everything that went into one decision.
struct Decision {
  static constexpr std::size_t kMaxCandidates = 16;
  std::uint32_t at_submap = 0;  ///< Closed submaps when it was made.
  double u_r = 0;               ///< U_r at the decision.
  bool triggered = false;       ///< U_r > 1 and the method revisits.
  bool continuing = false;      ///< An ongoing revisit was kept (same target, new path).
  std::int32_t ended = -1;      ///< The revisit that ended at this decision (its submap), or -1 …
  std::string_view ended_reason;  ///< … and why: "target_reached", "loop_closure", …
  Action action = Action::kExplore;
  std::size_t candidate_count = 0;
  std::array<CandidateTerms, kMaxCandidates> candidates{};
  std::int32_t chosen = -1;  ///< Index into candidates, -1 when none.
  std::string_view reason;   ///< Why (static text): "u_r_below_threshold", "no_candidates", …
  double nbv_value = 0;      ///< Best branch value of the next-best-view call (when made).
  std::uint32_t behind = 0;  ///< Closed submaps that waited for the back end (DecisionInputs).
  std::span<const planning::PlanPose> path;  ///< Valid until the next Decide.
};

/// What Decide needs from the rest of the pipeline.
struct DecisionInputs {
  std::uint32_t submaps = 0;   ///< Closed submaps so far (the newest is submaps − 1).
  planning::PlanPose current;  ///< The vehicle now (estimated), for planning.
  geometry::Pose3 x_r;         ///< The newest base pose (estimate) …
  slam::Mat6 sigma_r = slam::Mat6::Zero();  ///< … and its 6 × 6 tangent marginal.
  double u_r = 0;                           ///< U_r of Eq. 5.
  std::span<const geometry::Pose3> bases;   ///< Base pose estimate of every closed submap.
  /// The sweep of every closed submap (as many as bases), or empty: a revisit then flies to the
  /// target's base pose and ends there.
  std::span<const Sweep> sweeps;
  const saliency::GlossyIndex* index = nullptr;
  /// Closed submaps already waiting behind this one for the back end: when it is not 0 the back
  /// end is behind, and the decision holds (kHold, "back_end_behind": no new path, the vehicle
  /// goes on with the one it has) so that the back end can catch up; an ongoing revisit is kept
  /// for the next decision. Never twice in a row: a back end that stays behind still gets a
  /// plan at every second decision, so the mission does not stall.
  std::uint32_t behind = 0;
};

/// The policy.
class Policy {
 public:
  /// Arena bytes Init takes.
  static std::size_t RequiredBytes(const PolicyOptions& o) noexcept;
  /// Takes storage from `arena`; refuses options out of range (revisit_candidates in
  /// [1, Decision::kMaxCandidates], α in [0, 1], a positive virtual odometry model, …).
  [[nodiscard]] Status Init(alloc::Arena& arena, const PolicyOptions& o);

  /// Algorithm 1 for the submap just closed. Uses the planner's cached tree (RevisitPath,
  /// PathGain) or grows it (Plan) with `cc`, which must be up to date with the global map.
  /// Revisit paths start at the tree's root: when the root is not `in.current`, Plan is called
  /// first to re-root the tree there. Errors only on bad inputs (no index for `ours`, fewer
  /// base poses than submaps) or a failing virtual odometry.
  [[nodiscard]] Result<const Decision*> Decide(const DecisionInputs& in,
                                               planning::NbvPlanner& planner,
                                               planning::CollisionChecker& cc);
  /// Tells the policy that a loop closure with `submap` was accepted (ends a revisit of it).
  void OnLoopClosure(std::uint32_t submap) noexcept;

  /// Whether a revisit is under way (it ends at a later Decide).
  [[nodiscard]] bool Revisiting() const noexcept { return target_ >= 0; }
  /// Revisits started so far (a continued one counts once).
  [[nodiscard]] std::uint64_t Revisits() const noexcept { return revisits_; }
  /// Decisions that held because the back end was behind (DecisionInputs::behind).
  [[nodiscard]] std::uint64_t HeldBehind() const noexcept { return held_behind_count_; }
  /// The last decision (what Decide returned).
  [[nodiscard]] const Decision& Last() const noexcept { return decision_; }

 private:
  struct Context;  // one Decide call's inputs and its next-best-view call, if made

  // Makes the planner's tree root the current pose (a Plan call) unless it already is.
  void EnsureRooted(Context& ctx);
  // GETREVISITTRAJECTORY, PROPAGATEVIRTUALODOM and GETSENSORINFOGAIN for `submap` into
  // decision_.candidates[slot]; an unreachable one enters the cool-down.
  // The path goes through the target's sweep from pose `from` on (SweepGoal); from its
  // first pose on, when the vehicle is at the previous one, straight through the rest. Until the
  // vehicle is at the sweep's first pose the path sent ends there (send_poses_): it waits for
  // the next submap, so that the sweep is flown again as one submap, as the target was.
  [[nodiscard]] Status Evaluate(Context& ctx, std::uint32_t submap, std::size_t slot,
                                std::size_t from = 0);
  // The poses a revisit of `submap` flies through, in the world (first, base, last; only the
  // base without a sweep); returns how many.
  std::size_t SweepGoal(const DecisionInputs& in, std::uint32_t submap,
                        std::array<planning::PlanPose, kSweepPoses>& goal) const noexcept;
  // Eq. 6 and 7 over the reachable candidates; returns the index of the best, or -1.
  std::int32_t Score() noexcept;
  // Copies candidate `slot`'s stored path prefix into path_ and starts or keeps the revisit.
  void Revisit(std::size_t slot) noexcept;
  void EndRevisit(std::uint32_t submaps, std::string_view why) noexcept;
  void CoolDown(std::uint32_t submap, std::uint32_t submaps) noexcept;
  [[nodiscard]] bool CoolingDown(std::uint32_t submap, std::uint32_t submaps) const noexcept;
  // Not cooling down, and not already within reached_m of the vehicle.
  [[nodiscard]] bool Eligible(const DecisionInputs& in, std::uint32_t submap) const noexcept;
  [[nodiscard]] Status Candidates(Context& ctx);       // method kOurs
  [[nodiscard]] Status RandomCandidate(Context& ctx);  // method kRandomRevisit
  void NextBestView(Context& ctx);

  PolicyOptions options_;
  Decision decision_;
  bool ready_ = false;
  alloc::FixedVector<planning::PlanPose> path_;     // the decision's path (max_path)
  alloc::FixedVector<planning::PlanPose> scratch_;  // one whole revisit path (max_revisit_path)
  alloc::FixedVector<geometry::Pose3> virtual_path_;
  std::span<planning::PlanPose> candidate_paths_;  // each candidate's first max_path poses
  std::span<saliency::Candidate> ranked_;          // TopCandidates, every past submap
  std::span<std::uint32_t> eligible_;              // random_revisit's draw
  std::span<std::int64_t> blocked_until_;          // per submap: skipped while submaps < this
  bool held_behind_ = false;                       // the last decision held (back end behind)
  std::uint64_t held_behind_count_ = 0;
  std::int32_t target_ = -1;    // the submap being revisited
  bool target_closed_ = false;  // OnLoopClosure(target_) since the last Decide
  std::size_t sweep_next_ = 0;  // the target's first sweep pose not yet reached
  // Sweep poses the last revisit path went through (it may stop at the first, or be cut).
  std::size_t sweep_sent_ = 0;
  std::size_t revisit_decisions_ = 0;  // decisions that sent a path of the current revisit
  // Per candidate slot: the poses of its path to send (the path up to the sweep's first pose,
  // while the vehicle is not there yet), and the sweep poses that prefix goes through.
  std::array<std::size_t, Decision::kMaxCandidates> send_poses_{};
  std::array<std::size_t, Decision::kMaxCandidates> send_through_{};
  std::uint64_t revisits_ = 0;
  std::mt19937_64 rng_;
};

}  // namespace glossy::policy
