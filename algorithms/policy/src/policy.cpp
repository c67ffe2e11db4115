// SPDX-License-Identifier: MIT
#include "policy/policy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "hal/messages.hpp"

namespace glossy::policy {
namespace {

using planning::PlanPose;

constexpr std::size_t kSlack = 64;  // alignment padding per arena allocation
// Decisions of one revisit that may stop its path at the sweep's first pose: after them a
// vehicle that did not get there (an estimate off, a surface in the way) flies the whole path.
constexpr std::size_t kWaitDecisions = 2;

// Uniform integer in [0, n), n > 0, by rejection (the same on every standard library, unlike
// std::uniform_int_distribution).
std::uint64_t UniformIndex(std::mt19937_64& rng, std::uint64_t n) noexcept {
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  for (;;) {
    const std::uint64_t r = rng();
    if (r < limit) return r % n;
  }
}

// The planning pose of a base pose: its position and heading (a hovering vehicle plans with
// roll = pitch = 0).
PlanPose PlanPoseOf(const geometry::Pose3& base) noexcept {
  return {base.t, geometry::ToEulerZYX(base.R).yaw_rad};
}

// Whether the vehicle is at a pose: within reached_m and reached_rad of it.
bool At(const PlanPose& vehicle, const PlanPose& pose, const PolicyOptions& o) noexcept {
  return (vehicle.position - pose.position).norm() <= o.reached_m &&
         std::fabs(geometry::WrapAngle(vehicle.yaw_rad - pose.yaw_rad)) <= o.reached_rad;
}

bool SamePose(const PlanPose& a, const PlanPose& b) noexcept {
  return (a.position - b.position).norm() <= 1e-6 &&
         std::fabs(geometry::WrapAngle(a.yaw_rad - b.yaw_rad)) <= 1e-6;
}

// Whether one candidate beats another: higher P_k, then higher S_s, then the older submap.
bool Better(const CandidateTerms& a, const CandidateTerms& b) noexcept {
  if (a.p_k != b.p_k) return a.p_k > b.p_k;
  if (a.glossy_score != b.glossy_score) return a.glossy_score > b.glossy_score;
  return a.submap < b.submap;
}

}  // namespace

std::string_view ActionName(Action a) noexcept {
  switch (a) {
    case Action::kExplore:
      return "explore";
    case Action::kRevisit:
      return "revisit";
    case Action::kComplete:
      return "complete";
    case Action::kHold:
      return "hold";
  }
  return "unknown";
}

PolicyOptions PolicyOptionsFromConfig(const config::Config& c) {
  PolicyOptions o;
  o.method = c.policy.method;
  o.revisit_candidates = static_cast<std::size_t>(c.policy.revisit_candidates);
  o.allowed_d_opt = c.policy.allowed_d_opt;
  o.alpha = c.policy.alpha;
  o.exclude_recent = static_cast<std::size_t>(c.policy.exclude_recent_submaps);
  o.cooldown_submaps = static_cast<std::size_t>(c.policy.revisit_cooldown_submaps);
  o.reached_m = c.policy.revisit_reached_m;
  o.reached_rad = c.policy.revisit_reached_deg * std::numbers::pi / 180.0;
  const auto vec = [](const config::Vec3& v) { return slam::Vec3(v[0], v[1], v[2]); };
  o.virtual_odometry.odometry_xyh_variance = vec(c.slam.odometry_xyh_variance);
  o.virtual_odometry.absolute_zpr_variance = vec(c.slam.absolute_zpr_variance);
  o.virtual_odometry.virtual_velocity_mps = c.planner.virtual_velocity_mps;
  o.virtual_odometry.reference_duration_s =
      c.hal.sonar.rate_hz > 0
          ? static_cast<double>(c.capacities.scans_per_submap) / c.hal.sonar.rate_hz
          : 0.0;
  o.max_submaps = static_cast<std::size_t>(c.capacities.max_submaps);
  o.max_path = static_cast<std::size_t>(hal::kMaxWaypoints);
  o.max_revisit_path = static_cast<std::size_t>(c.capacities.rrt_max_nodes) + kSweepPoses;
  o.seed = c.hal.seed;
  return o;
}

std::size_t Policy::RequiredBytes(const PolicyOptions& o) noexcept {
  return o.max_path * sizeof(PlanPose) + o.max_revisit_path * sizeof(PlanPose) +
         o.max_revisit_path * sizeof(geometry::Pose3) +
         Decision::kMaxCandidates * o.max_path * sizeof(PlanPose) +
         o.max_submaps *
             (sizeof(saliency::Candidate) + sizeof(std::uint32_t) + sizeof(std::int64_t)) +
         7 * kSlack;
}

Status Policy::Init(alloc::Arena& arena, const PolicyOptions& o) {
  if (ready_) return Status::Error(ErrorCode::kFailedPrecondition, "policy: Init called twice");
  if (o.revisit_candidates < 1 || o.revisit_candidates > Decision::kMaxCandidates) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "policy.revisit_candidates: %zu, must be in [1, %zu]",
                         o.revisit_candidates, Decision::kMaxCandidates);
  }
  if (!(o.allowed_d_opt > 0)) {
    return Status::Error(ErrorCode::kInvalidArgument, "policy.allowed_d_opt: must be positive");
  }
  if (!(o.alpha >= 0 && o.alpha <= 1)) {
    return Status::Error(ErrorCode::kInvalidArgument, "policy.alpha: %g, must be in [0, 1]",
                         o.alpha);
  }
  if (!(o.reached_m >= 0)) {
    return Status::Error(ErrorCode::kInvalidArgument, "policy.revisit_reached_m: negative");
  }
  if (!(o.reached_rad > 0)) {
    return Status::Error(ErrorCode::kInvalidArgument, "policy.revisit_reached_deg: not positive");
  }
  const slam::VirtualOdometryModel& m = o.virtual_odometry;
  if (!(m.virtual_velocity_mps > 0) || !(m.reference_duration_s > 0) ||
      !(m.odometry_xyh_variance.array() > 0).all() ||
      !(m.absolute_zpr_variance.array() > 0).all()) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "policy: virtual odometry needs a positive planner.virtual_velocity_mps, "
                         "submap duration and slam.* variances");
  }
  if (o.max_submaps < 1 || o.max_path < 1 || o.max_revisit_path < 1 + kSweepPoses) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "policy: max_submaps %zu, max_path %zu, max_revisit_path %zu too small",
                         o.max_submaps, o.max_path, o.max_revisit_path);
  }
  options_ = o;
  GLOSSY_RETURN_IF_ERROR(path_.Init(arena, o.max_path));
  GLOSSY_RETURN_IF_ERROR(scratch_.Init(arena, o.max_revisit_path));
  GLOSSY_RETURN_IF_ERROR(virtual_path_.Init(arena, o.max_revisit_path));
  GLOSSY_RETURN_IF_ERROR(
      arena.AllocateInto(candidate_paths_, Decision::kMaxCandidates * o.max_path));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(ranked_, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(eligible_, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(blocked_until_, o.max_submaps));
  std::fill(blocked_until_.begin(), blocked_until_.end(), std::int64_t{0});
  rng_.seed(o.seed);
  target_ = -1;
  target_closed_ = false;
  sweep_next_ = 0;
  sweep_sent_ = 0;
  revisit_decisions_ = 0;
  revisits_ = 0;
  decision_ = Decision{};
  ready_ = true;
  return Status::Ok();
}

struct Policy::Context {
  const DecisionInputs& in;
  planning::NbvPlanner& planner;
  planning::CollisionChecker& cc;
  bool planned = false;  // Plan was called in this decision (step holds its result)
  planning::NbvStep step;
};

void Policy::OnLoopClosure(std::uint32_t submap) noexcept {
  if (target_ >= 0 && static_cast<std::uint32_t>(target_) == submap) target_closed_ = true;
}

void Policy::CoolDown(std::uint32_t submap, std::uint32_t submaps) noexcept {
  if (submap >= blocked_until_.size()) return;
  blocked_until_[submap] =
      static_cast<std::int64_t>(submaps) + static_cast<std::int64_t>(options_.cooldown_submaps);
}

bool Policy::CoolingDown(std::uint32_t submap, std::uint32_t submaps) const noexcept {
  return submap >= blocked_until_.size() ||
         static_cast<std::int64_t>(submaps) < blocked_until_[submap];
}

bool Policy::Eligible(const DecisionInputs& in, std::uint32_t submap) const noexcept {
  // A base pose within reached_m of the vehicle is already reached: a revisit to it would end
  // at the next decision without the vehicle moving.
  return submap < in.bases.size() && !CoolingDown(submap, in.submaps) &&
         (in.bases[submap].t - in.current.position).norm() > options_.reached_m;
}

void Policy::EnsureRooted(Context& ctx) {
  if (ctx.planned) return;
  const std::span<const planning::TreeNode> nodes = ctx.planner.Nodes();
  const std::int32_t root = ctx.planner.Root();
  if (root >= 0 && static_cast<std::size_t>(root) < nodes.size()) {
    const PlanPose& r = nodes[static_cast<std::size_t>(root)].pose;
    if ((r.position - ctx.in.current.position).norm() <= 1e-6 &&
        std::fabs(geometry::WrapAngle(r.yaw_rad - ctx.in.current.yaw_rad)) <= 1e-6) {
      return;  // the cached tree starts where the vehicle is
    }
  }
  // Re-root the cached tree at the vehicle (Plan keeps it when the vehicle is at one of its
  // nodes, and grows it), so that revisit paths start at x(t).
  ctx.step = ctx.planner.Plan(ctx.in.current, ctx.cc);
  ctx.planned = true;
  decision_.nbv_value = ctx.step.best_value;
}

std::size_t Policy::SweepGoal(const DecisionInputs& in, std::uint32_t submap,
                              std::array<PlanPose, kSweepPoses>& goal) const noexcept {
  const geometry::Pose3& base = in.bases[submap];
  if (submap >= in.sweeps.size()) {
    goal[0] = PlanPoseOf(base);
    return 1;
  }
  const Sweep& s = in.sweeps[submap];
  goal[0] = PlanPoseOf(base * s.first_in_base);
  goal[1] = PlanPoseOf(base);
  goal[2] = PlanPoseOf(base * s.last_in_base);
  return kSweepPoses;
}

Status Policy::Evaluate(Context& ctx, std::uint32_t submap, std::size_t slot, std::size_t from) {
  CandidateTerms& t = decision_.candidates[slot];
  t = CandidateTerms{};
  t.submap = submap;
  std::array<PlanPose, kSweepPoses> goal;
  const std::size_t n = SweepGoal(ctx.in, submap, goal);
  from = std::min(from, n - 1);
  const PlanPose& now = ctx.in.current;
  // On the sweep (at the pose before `from`, or at its first one): straight through the rest,
  // as the target's submap was flown, when that is free.
  bool direct = false;
  const bool on_sweep = from > 0 ? At(now, goal[from - 1], options_) : At(now, goal[0], options_);
  if (on_sweep && scratch_.capacity() >= 1 + n - from) {
    scratch_.Clear();
    (void)scratch_.PushBack(now);
    for (std::size_t j = from; j < n; ++j) {
      if (!SamePose(goal[j], scratch_[scratch_.size() - 1])) (void)scratch_.PushBack(goal[j]);
    }
    direct = true;
    for (std::size_t e = 0; direct && e + 1 < scratch_.size(); ++e) {
      direct = ctx.cc.CheckEdge(scratch_[e], scratch_[e + 1]) == planning::Blocked::kNo;
    }
  }
  int tree_edges = 0;
  if (!direct && !ctx.planner
                      .RevisitPath(std::span<const PlanPose>(goal.data() + from, n - from), ctx.cc,
                                   scratch_, &tree_edges)
                      .ok()) {
    // No collision-free path along the tree (or one too long to hold): a failed candidate.
    CoolDown(submap, ctx.in.submaps);
    return Status::Ok();
  }
  // What is sent: the whole path, or while the vehicle is not yet at the sweep's first pose
  // the path up to it (the vehicle waits there for the next submap, so that the sweep is flown
  // again as one submap). Scored on the whole path either way.
  send_poses_[slot] = scratch_.size();
  send_through_[slot] = n - from;
  if (from == 0 && n > 1 && !on_sweep && (target_ < 0 || revisit_decisions_ < kWaitDecisions)) {
    for (std::size_t i = static_cast<std::size_t>(std::max(tree_edges, 0)); i < scratch_.size();
         ++i) {
      if (SamePose(scratch_[i], goal[0])) {
        send_poses_[slot] = i + 1;
        send_through_[slot] = 1;
        break;
      }
    }
  }
  t.reachable = true;
  t.path_poses = scratch_.size();
  virtual_path_.Clear();
  for (std::size_t i = 0; i < scratch_.size(); ++i) {
    const PlanPose& p = scratch_[i];
    if (i > 0) t.path_length_m += (p.position - scratch_[i - 1].position).norm();
    (void)virtual_path_.PushBack(geometry::Pose3{geometry::FromEulerZYX(0, 0, p.yaw_rad),
                                                 p.position});  // capacities are equal
  }
  // PROPAGATEVIRTUALODOM: Σ_k at the end of the path (Fig. 6), U_k of Eq. 7 before
  // normalisation.
  const Result<slam::VirtualOdometryResult> v = slam::PropagateVirtualOdometry(
      ctx.in.x_r, ctx.in.sigma_r,
      std::span<const geometry::Pose3>(virtual_path_.data(), virtual_path_.size()),
      options_.virtual_odometry);
  if (!v.ok()) return v.status();
  t.u_k_raw = v.value().d_opt / options_.allowed_d_opt;
  // GETSENSORINFOGAIN: unknown voxels swept along the path, each counted once.
  t.gain_raw = ctx.planner.PathGain(std::span<const PlanPose>(scratch_.data(), scratch_.size()));
  const std::size_t keep = std::min(scratch_.size(), options_.max_path);
  std::copy_n(scratch_.data(), keep,
              candidate_paths_.begin() + static_cast<std::ptrdiff_t>(slot * options_.max_path));
  return Status::Ok();
}

std::int32_t Policy::Score() noexcept {
  Decision& d = decision_;
  double max_u = 0, max_gain = 0;
  for (std::size_t k = 0; k < d.candidate_count; ++k) {
    const CandidateTerms& t = d.candidates[k];
    if (!t.reachable) continue;
    max_u = std::max(max_u, t.u_k_raw);
    max_gain = std::max(max_gain, t.gain_raw);
  }
  std::int32_t best = -1;
  for (std::size_t k = 0; k < d.candidate_count; ++k) {
    CandidateTerms& t = d.candidates[k];
    if (!t.reachable) continue;
    t.u_k = max_u > 0 ? t.u_k_raw / max_u : 0.0;
    t.gain_k = max_gain > 0 ? t.gain_raw / max_gain : 0.0;
    // Eq. 6.
    t.p_k = -(options_.alpha * t.u_k - (1 - options_.alpha) * t.gain_k);
    if (best < 0 || Better(t, d.candidates[static_cast<std::size_t>(best)])) {
      best = static_cast<std::int32_t>(k);
    }
  }
  return best;
}

void Policy::Revisit(std::size_t slot) noexcept {
  Decision& d = decision_;
  CandidateTerms& t = d.candidates[slot];
  t.chosen = true;
  d.chosen = static_cast<std::int32_t>(slot);
  d.action = Action::kRevisit;
  const std::size_t send = std::min(t.path_poses, send_poses_[slot]);
  const std::size_t keep = std::min(send, options_.max_path);
  (void)path_.Resize(keep);  // keep <= max_path, its capacity
  std::copy_n(candidate_paths_.begin() + static_cast<std::ptrdiff_t>(slot * options_.max_path),
              keep, path_.data());
  if (!d.continuing) {
    target_ = static_cast<std::int32_t>(t.submap);
    target_closed_ = false;
    sweep_next_ = 0;
    revisit_decisions_ = 0;
    ++revisits_;
  }
  ++revisit_decisions_;
  // Not cut before the last sweep pose it was to go through: progress can count up to there.
  sweep_sent_ = send <= options_.max_path ? sweep_next_ + send_through_[slot] : sweep_next_;
}

void Policy::EndRevisit(std::uint32_t submaps, std::string_view why) noexcept {
  decision_.ended = target_;
  decision_.ended_reason = why;
  CoolDown(static_cast<std::uint32_t>(target_), submaps);
  target_ = -1;
  target_closed_ = false;
  sweep_next_ = 0;
  sweep_sent_ = 0;
}

Status Policy::Candidates(Context& ctx) {
  const DecisionInputs& in = ctx.in;
  Decision& d = decision_;
  if (in.index == nullptr) {
    return Status::Error(ErrorCode::kInvalidArgument, "policy: method ours needs a GloSSy index");
  }
  // GETSALIENTREVISITPOSES(N): the best by S_s, skipping those cooling down; every past submap
  // is ranked so that N eligible ones remain when some are skipped.
  const std::size_t ranked = in.index->TopCandidates(
      options_.exclude_recent, ranked_.first(std::min(ranked_.size(), in.index->size())));
  const std::size_t newest_allowed =
      in.submaps > options_.exclude_recent ? in.submaps - options_.exclude_recent : 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < ranked && n < options_.revisit_candidates; ++i) {
    const saliency::Candidate& c = ranked_[i];
    if (c.submap >= newest_allowed || !Eligible(in, c.submap)) continue;
    if (n == 0) EnsureRooted(ctx);
    d.candidate_count = n + 1;
    GLOSSY_RETURN_IF_ERROR(Evaluate(ctx, c.submap, n));
    d.candidates[n].glossy_score = c.score;
    ++n;
  }
  if (n == 0) {
    d.reason = "no_candidates";
    return Status::Ok();
  }
  const std::int32_t best = Score();
  if (best < 0) {
    d.reason = "no_reachable_candidate";
    return Status::Ok();
  }
  d.reason = "revisit_chosen";
  Revisit(static_cast<std::size_t>(best));
  return Status::Ok();
}

Status Policy::RandomCandidate(Context& ctx) {
  const DecisionInputs& in = ctx.in;
  Decision& d = decision_;
  const std::size_t newest_allowed =
      std::min({in.submaps > options_.exclude_recent ? in.submaps - options_.exclude_recent : 0,
                in.bases.size(), eligible_.size()});
  std::size_t n = 0;
  for (std::uint32_t s = 0; s < newest_allowed; ++s) {
    if (Eligible(in, s)) eligible_[n++] = s;
  }
  if (n == 0) {
    d.reason = "no_candidates";
    return Status::Ok();
  }
  // Draws without replacement until one is reachable, at most kMaxCandidates attempts.
  const std::size_t attempts = std::min(n, Decision::kMaxCandidates);
  std::int32_t chosen = -1;
  for (std::size_t a = 0; a < attempts && chosen < 0; ++a) {
    const std::size_t j = a + static_cast<std::size_t>(UniformIndex(rng_, n - a));
    std::swap(eligible_[a], eligible_[j]);
    if (a == 0) EnsureRooted(ctx);
    d.candidate_count = a + 1;
    GLOSSY_RETURN_IF_ERROR(Evaluate(ctx, eligible_[a], a));
    if (d.candidates[a].reachable) chosen = static_cast<std::int32_t>(a);
  }
  if (chosen < 0) {
    d.reason = "no_reachable_candidate";
    return Status::Ok();
  }
  (void)Score();  // the record's U_k, Gain_k and P_k (the one reachable draw)
  d.reason = "random_revisit";
  Revisit(static_cast<std::size_t>(chosen));
  return Status::Ok();
}

void Policy::NextBestView(Context& ctx) {
  Decision& d = decision_;
  if (!ctx.planned) {
    ctx.step = ctx.planner.Plan(ctx.in.current, ctx.cc);
    ctx.planned = true;
  }
  const planning::NbvStep& step = ctx.step;
  d.nbv_value = step.best_value;
  d.chosen = -1;
  path_.Clear();
  if (step.start_blocked) {
    d.action = Action::kHold;
    d.reason = "start_blocked";
    return;
  }
  if (step.complete || step.best_node < 0) {
    d.action = Action::kComplete;
    d.reason = "exploration_complete";
    return;
  }
  d.action = Action::kExplore;
  // The best branch, root first, cut to max_path poses (its first ones).
  const std::span<const planning::TreeNode> nodes = ctx.planner.Nodes();
  std::size_t length = 0;
  for (std::int32_t cur = step.best_node; cur >= 0;
       cur = nodes[static_cast<std::size_t>(cur)].parent)
    ++length;
  (void)path_.Resize(std::min(length, options_.max_path));
  std::size_t k = length;
  for (std::int32_t cur = step.best_node; cur >= 0;
       cur = nodes[static_cast<std::size_t>(cur)].parent) {
    if (--k < path_.size()) path_[k] = nodes[static_cast<std::size_t>(cur)].pose;
  }
}

Result<const Decision*> Policy::Decide(const DecisionInputs& in, planning::NbvPlanner& planner,
                                       planning::CollisionChecker& cc) {
  if (!ready_) return Status::Error(ErrorCode::kFailedPrecondition, "policy: Decide before Init");
  if (in.submaps > in.bases.size()) {
    return Status::Error(ErrorCode::kInvalidArgument, "policy: %u submaps but %zu base poses",
                         in.submaps, in.bases.size());
  }
  decision_ = Decision{};
  path_.Clear();
  Decision& d = decision_;
  d.at_submap = in.submaps;
  d.u_r = in.u_r;
  const bool revisits =
      options_.method == Method::kOurs || options_.method == Method::kRandomRevisit;
  const bool over = in.u_r > 1;  // Algorithm 1's trigger, U_r(t) > 1
  d.triggered = revisits && over;
  d.behind = in.behind;
  if (in.behind > 0 && !held_behind_) {
    // The back end is behind: no planning now (it is the back end's last stage), nothing ended.
    held_behind_ = true;
    ++held_behind_count_;
    d.action = Action::kHold;
    d.reason = "back_end_behind";
    return &decision_;
  }
  held_behind_ = false;
  Context ctx{in, planner, cc, false, {}};

  // An ongoing revisit: ended, or kept with a new path from here to the same target.
  if (target_ >= 0) {
    const auto target = static_cast<std::uint32_t>(target_);
    std::string_view end;
    std::array<PlanPose, kSweepPoses> goal;
    const std::size_t n = target < in.bases.size() ? SweepGoal(in, target, goal) : 0;
    // Progress along the sweep, up to the last pose the last decision sent the vehicle through
    // (its poses are often closer together than reached_m, so the vehicle is near all of them
    // when it is near one): the furthest not yet passed that the vehicle is at.
    for (std::size_t j = std::min(sweep_sent_, n); j > sweep_next_; --j) {
      if (At(in.current, goal[j - 1], options_)) {
        sweep_next_ = j;
        break;
      }
    }
    if (target_closed_) {
      end = "loop_closure";
    } else if (target >= in.bases.size()) {
      end = "target_unknown";
    } else if (sweep_next_ >= n) {
      end = "target_reached";  // the sweep flown again (without one: the base pose reached)
    } else if (!over) {
      end = "u_r_below_threshold";
    } else {
      EnsureRooted(ctx);
      d.candidate_count = 1;
      GLOSSY_RETURN_IF_ERROR(Evaluate(ctx, target, 0, sweep_next_));
      if (d.candidates[0].reachable) {
        (void)Score();
        d.continuing = true;
        d.reason = "continuing_revisit";
        Revisit(0);
        d.path = {path_.data(), path_.size()};
        return &decision_;
      }
      end = "target_unreachable";  // Evaluate put it in the cool-down; EndRevisit renews it
    }
    EndRevisit(in.submaps, end);
    d.candidate_count = 0;
    d.candidates[0] = CandidateTerms{};
  }

  if (!revisits) {
    d.reason = "method_never_revisits";
  } else if (!over) {
    d.reason = "u_r_below_threshold";
  } else if (options_.method == Method::kOurs) {
    GLOSSY_RETURN_IF_ERROR(Candidates(ctx));
  } else {
    GLOSSY_RETURN_IF_ERROR(RandomCandidate(ctx));
  }
  if (d.action != Action::kRevisit) NextBestView(ctx);
  d.path = {path_.data(), path_.size()};
  return &decision_;
}

}  // namespace glossy::policy
