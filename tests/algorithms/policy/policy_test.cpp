// SPDX-License-Identifier: MIT
#include "policy/policy.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <set>
#include <vector>

#include "config/config.hpp"
#include "hal/messages.hpp"
#include "hal/sim/world.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/global_map.hpp"
#include "no_allocation.hpp"
#include "planning/collision.hpp"
#include "planning/nbv.hpp"
#include "room.hpp"
#include "saliency/glossy.hpp"
#include "slam/uncertainty.hpp"

namespace glossy::policy {
namespace {

using planning::PlanPose;
constexpr double kDeg = std::numbers::pi / 180.0;

// The known free room of planning_test.cpp (tests/support/room.hpp).
const hal::sim::World& RoomWorld() { return testing::Room(); }
using testing::RoomMap;
hal::SonarFan Fan(double pitch_deg = -10) { return testing::RoomFan(pitch_deg); }

// The map and its checker, with the room observed by full turns from three places (so that a
// band through the room is known free and the rest partly unknown: revisit paths have gains).
struct Scene {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  mapping::GlobalMap map;
  planning::CollisionChecker cc{Eigen::Vector3d(0.9, 0.6, 0.5)};
  std::vector<std::unique_ptr<mapping::OwnedSubmapMap>> submaps;
  Scene() : memory(mapping::GlobalMap::RequiredBytes(RoomMap()) + (8 << 20)), arena(memory) {
    EXPECT_TRUE(map.Init(arena, RoomMap()).ok());
    for (const Eigen::Vector3d& at : {Eigen::Vector3d(0, 0, 1.5), Eigen::Vector3d(1.5, 1.0, 1.5),
                                      Eigen::Vector3d(-1.5, -1.0, 1.5)}) {
      for (double pitch : {-30.0, 0.0, 30.0}) {
        std::vector<PlanPose> poses;
        poses.reserve(90);
        for (int k = 0; k < 90; ++k) poses.push_back({at, k * 4 * kDeg});
        Observe(poses, Fan(pitch));
      }
    }
    cc.Update(map);
  }
  void Observe(const std::vector<PlanPose>& poses, const hal::SonarFan& fan) {
    auto m = testing::CastSubmap(RoomWorld(), poses, fan);
    map.Fuse(static_cast<std::uint32_t>(submaps.size()), *m, geometry::Pose3::Identity());
    submaps.push_back(std::move(m));
  }
};

// Built once: every test reads the same map (the checker's counters are all it changes).
Scene& SharedScene() {
  static Scene* scene = new Scene();  // never destroyed: outlives every test
  return *scene;
}

planning::NbvOptions PlannerOptions() {
  planning::NbvOptions o;
  o.fan = Fan();
  o.iterations = 150;
  o.max_nodes = 2000;
  o.min_gain = 30;
  o.seed = 7;
  return o;
}

struct TestPlanner {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  planning::NbvPlanner planner;
  TestPlanner(const planning::NbvOptions& o, const mapping::GlobalMap& map)
      : memory(planning::NbvPlanner::RequiredBytes(o, map.Size())), arena(memory) {
    EXPECT_TRUE(planner.Init(arena, o, map).ok());
  }
};

// Table III's noise; a submap lasts 10 s.
PolicyOptions TestOptions(Method method = Method::kOurs) {
  PolicyOptions o;
  o.method = method;
  o.revisit_candidates = 3;
  o.allowed_d_opt = 0.1;
  o.alpha = 0.6;
  o.exclude_recent = 2;
  o.cooldown_submaps = 5;
  o.reached_m = 0.75;
  o.virtual_odometry.odometry_xyh_variance = slam::Vec3(4.14e-3, 4.14e-3, 2.7e-5);
  o.virtual_odometry.absolute_zpr_variance = slam::Vec3(1e-5, 1e-8, 1e-8);
  o.virtual_odometry.virtual_velocity_mps = 0.5;
  o.virtual_odometry.reference_duration_s = 10;
  o.max_submaps = 32;
  o.max_path = static_cast<std::size_t>(hal::kMaxWaypoints);
  o.max_revisit_path = 2000 + kSweepPoses;
  o.seed = 1;
  return o;
}

struct TestPolicy {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  Policy policy;
  explicit TestPolicy(const PolicyOptions& o) : memory(Policy::RequiredBytes(o)), arena(memory) {
    const Status s = policy.Init(arena, o);
    EXPECT_TRUE(s.ok()) << s.c_str();
  }
};

geometry::Pose3 Base(double x, double y, double z, double yaw) {
  return {geometry::FromEulerZYX(0, 0, yaw), Eigen::Vector3d(x, y, z)};
}

// Six closed submaps. Word sets (dictionary of 8): W0 = {0, 1, 2}, W1 = {0}, W2 = {3, 4},
// W3 = {0, 1}, W4 = {0, 5}, W5 = {0}. N = 6; n_0 = 5, n_1 = 2, n_2 … n_5 = 1, so (Eq. 1)
// G0 = log2(6/5) + log2(3) + log2(6), G1 = log2(6/5), G2 = 2·log2(6), G3 = log2(6/5) + log2(3),
// G4 = log2(6/5) + log2(6), G5 = log2(6/5); G_max = G2, and S = G / G2 (Eq. 2). With the two
// newest excluded the ranking is 2, 0, 3, 1.
double HandScore(std::uint32_t s) {
  const double a = std::log2(6.0 / 5.0), b = std::log2(3.0), c = std::log2(6.0);
  const double g[6] = {a + b + c, a, 2 * c, a + b, a + c, a};
  return g[s] / (2 * c);
}

struct World {
  Scene& scene = SharedScene();
  TestPlanner tp;
  std::vector<std::byte> index_memory;
  alloc::Arena index_arena;
  saliency::GlossyIndex index;
  std::vector<geometry::Pose3> bases;
  std::vector<Sweep> sweeps;  // empty, or one per base
  PlanPose current{{0, 0, 1.5}, 0.2};
  slam::Mat6 sigma_r = slam::Mat6::Zero();
  explicit World(const std::vector<std::vector<std::uint32_t>>& words =
                     {{0, 1, 2}, {0}, {3, 4}, {0, 1}, {0, 5}, {0}},
                 const planning::NbvOptions& planner_options = PlannerOptions())
      : tp(planner_options, scene.map),
        index_memory(saliency::GlossyIndex::RequiredBytes(32, 8)),
        index_arena(index_memory) {
    EXPECT_TRUE(index.Init(index_arena, 32, 8).ok());
    for (const auto& w : words) EXPECT_TRUE(index.AddSubmap(w).ok());
    bases = {Base(1.5, 1.0, 1.5, 0.3),   Base(-1.0, 1.2, 1.5, 2.0), Base(-1.5, -1.0, 1.4, -1.0),
             Base(0.8, -1.2, 1.6, -0.5), Base(1.0, 0.3, 1.5, 0.1),  Base(0, 0, 1.5, 0.2)};
    sigma_r.diagonal() << 2e-2, 2e-2, 1e-5, 1e-8, 1e-8, 2e-4;
    (void)tp.planner.Plan(current, scene.cc);  // the cached tree, rooted at the vehicle
  }
  planning::NbvPlanner& Planner() { return tp.planner; }
  // Adds a closed submap (base at `base`, word set `words`).
  void Close(const geometry::Pose3& base, std::vector<std::uint32_t> words) {
    bases.push_back(base);
    EXPECT_TRUE(index.AddSubmap(words).ok());
  }
  DecisionInputs Inputs(double u_r) const {
    DecisionInputs in;
    in.submaps = static_cast<std::uint32_t>(bases.size());
    in.current = current;
    in.x_r = bases.back();
    in.sigma_r = sigma_r;
    in.u_r = u_r;
    in.bases = bases;
    in.sweeps = sweeps;
    in.index = &index;
    return in;
  }
  const Decision& Decide(Policy& p, double u_r) {
    const Result<const Decision*> r = p.Decide(Inputs(u_r), Planner(), scene.cc);
    EXPECT_TRUE(r.ok()) << r.status().c_str();
    return *r.value();
  }
};

PlanPose PlanPoseOf(const geometry::Pose3& b) { return {b.t, geometry::ToEulerZYX(b.R).yaw_rad}; }

// GETREVISITTRAJECTORY computed here, independently of the policy.
std::vector<PlanPose> RevisitPath(World& w, std::uint32_t submap, bool* ok) {
  std::vector<std::byte> memory(2001 * sizeof(PlanPose) + 64);
  alloc::Arena arena(memory);
  alloc::FixedVector<PlanPose> out;
  EXPECT_TRUE(out.Init(arena, 2001).ok());
  int edges = 0;
  *ok = w.Planner().RevisitPath(PlanPoseOf(w.bases[submap]), w.scene.cc, out, &edges).ok();
  return std::vector<PlanPose>(out.begin(), out.end());
}

// U_k before normalisation: slam::PropagateVirtualOdometry along `path` (yaw-only poses).
double HandUk(const World& w, const std::vector<PlanPose>& path, const PolicyOptions& o) {
  std::vector<geometry::Pose3> poses;
  poses.reserve(path.size());
  for (const PlanPose& p : path)
    poses.push_back(Base(p.position.x(), p.position.y(), p.position.z(), p.yaw_rad));
  const Result<slam::VirtualOdometryResult> r =
      slam::PropagateVirtualOdometry(w.bases.back(), w.sigma_r, poses, o.virtual_odometry);
  EXPECT_TRUE(r.ok());
  return r.value().d_opt / o.allowed_d_opt;
}

bool SamePose(const PlanPose& a, const PlanPose& b) {
  return (a.position - b.position).norm() < 1e-12 && std::fabs(a.yaw_rad - b.yaw_rad) < 1e-12;
}

// The candidates' terms against GETREVISITTRAJECTORY, PROPAGATEVIRTUALODOM and
// GETSENSORINFOGAIN computed here, Eq. 6 and 7 by hand, and the choice maximising P_k.
TEST(PolicyOurs, TermsNormalisationsAndChoiceMatchAHandComputation) {
  World w;
  const PolicyOptions o = TestOptions();
  TestPolicy tp(o);
  const std::uint64_t calls = w.Planner().Stats().calls;
  const Decision& d = w.Decide(tp.policy, 2.0);
  // The tree's root is the vehicle: the cached tree is used as it is.
  EXPECT_EQ(w.Planner().Stats().calls, calls);
  EXPECT_TRUE(d.triggered);
  EXPECT_FALSE(d.continuing);
  EXPECT_EQ(d.at_submap, 6U);
  EXPECT_EQ(d.u_r, 2.0);
  EXPECT_EQ(d.reason, "revisit_chosen");
  EXPECT_EQ(d.action, Action::kRevisit);
  ASSERT_EQ(d.candidate_count, 3U);
  const std::uint32_t expected[3] = {2, 0, 3};  // the hand ranking, top 3
  double max_u = 0, max_gain = 0;
  std::vector<std::vector<PlanPose>> paths;
  for (std::size_t k = 0; k < 3; ++k) {
    const CandidateTerms& t = d.candidates[k];
    EXPECT_EQ(t.submap, expected[k]);
    EXPECT_NEAR(t.glossy_score, HandScore(t.submap), 1e-12);
    bool ok = false;
    paths.push_back(RevisitPath(w, t.submap, &ok));
    ASSERT_TRUE(ok && t.reachable) << k;
    const std::vector<PlanPose>& path = paths.back();
    EXPECT_TRUE(SamePose(path.front(), w.current));
    EXPECT_TRUE(SamePose(path.back(), PlanPoseOf(w.bases[t.submap])));
    EXPECT_EQ(t.path_poses, path.size());
    double length = 0;
    for (std::size_t i = 1; i < path.size(); ++i)
      length += (path[i].position - path[i - 1].position).norm();
    EXPECT_NEAR(t.path_length_m, length, 1e-12);
    EXPECT_DOUBLE_EQ(t.u_k_raw, HandUk(w, path, o));
    EXPECT_GT(t.u_k_raw, 0);
    EXPECT_EQ(t.gain_raw, static_cast<double>(w.Planner().PathGain(path)));
    max_u = std::max(max_u, t.u_k_raw);
    max_gain = std::max(max_gain, t.gain_raw);
  }
  ASSERT_GT(max_gain, 0);
  std::size_t best = 0;
  std::vector<double> p(3);
  for (std::size_t k = 0; k < 3; ++k) {
    const CandidateTerms& t = d.candidates[k];
    EXPECT_DOUBLE_EQ(t.u_k, t.u_k_raw / max_u);
    EXPECT_DOUBLE_EQ(t.gain_k, t.gain_raw / max_gain);
    p[k] = -(0.6 * (t.u_k_raw / max_u) - 0.4 * (t.gain_raw / max_gain));
    EXPECT_NEAR(t.p_k, p[k], 1e-15);
    if (p[k] > p[best]) best = k;
  }
  EXPECT_EQ(d.chosen, static_cast<std::int32_t>(best));
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(d.candidates[k].chosen, k == best);
  // The path is the chosen candidate's revisit path, root (the vehicle) first.
  ASSERT_EQ(d.path.size(), paths[best].size());
  for (std::size_t i = 0; i < d.path.size(); ++i) EXPECT_TRUE(SamePose(d.path[i], paths[best][i]));
  EXPECT_TRUE(tp.policy.Revisiting());
  EXPECT_EQ(tp.policy.Revisits(), 1U);
  EXPECT_EQ(&tp.policy.Last(), &d);
}

TEST(PolicyOurs, AlphaOnePicksTheSmallestUncertaintyAndAlphaZeroTheLargestGain) {
  std::uint32_t picked[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    World w;
    PolicyOptions o = TestOptions();
    o.alpha = i == 0 ? 1.0 : 0.0;
    TestPolicy tp(o);
    const Decision& d = w.Decide(tp.policy, 3.0);
    ASSERT_EQ(d.action, Action::kRevisit);
    ASSERT_GE(d.chosen, 0);
    const CandidateTerms& c = d.candidates[static_cast<std::size_t>(d.chosen)];
    for (std::size_t k = 0; k < d.candidate_count; ++k) {
      const CandidateTerms& t = d.candidates[k];
      if (!t.reachable) continue;
      if (i == 0) {
        EXPECT_LE(c.u_k_raw, t.u_k_raw) << k;
        EXPECT_DOUBLE_EQ(t.p_k, -t.u_k);
      } else {
        EXPECT_GE(c.gain_raw, t.gain_raw) << k;
        EXPECT_DOUBLE_EQ(t.p_k, t.gain_k);
      }
    }
    picked[i] = c.submap;
  }
  // In this scene the nearest candidate is not the one that sweeps the most unknown space.
  EXPECT_NE(picked[0], picked[1]);
}

// Equal P_k: the higher GloSSy score wins, then the older submap.
TEST(PolicyOurs, TiesGoToTheHigherScoreThenTheOlderSubmap) {
  for (const bool equal_scores : {false, true}) {
    World w = equal_scores ? World({{0}, {0}, {0}, {0}, {0}, {0}}) : World();
    for (std::size_t s = 0; s < 4; ++s) w.bases[s] = Base(1.5, 1.0, 1.5, 0.3);  // one place
    PolicyOptions o = TestOptions();
    o.revisit_candidates = 16;
    TestPolicy tp(o);
    const Decision& d = w.Decide(tp.policy, 2.0);
    ASSERT_EQ(d.candidate_count, 4U);
    for (std::size_t k = 1; k < 4; ++k) EXPECT_EQ(d.candidates[k].p_k, d.candidates[0].p_k);
    ASSERT_GE(d.chosen, 0);
    EXPECT_EQ(d.candidates[static_cast<std::size_t>(d.chosen)].submap, equal_scores ? 0U : 2U);
  }
}

TEST(PolicyOurs, TriggersOnlyWhenUrExceedsOne) {
  for (const double u_r : {0.0, 1.0 - 1e-9, 1.0}) {
    World w;
    TestPolicy tp(TestOptions());
    const Decision& d = w.Decide(tp.policy, u_r);
    EXPECT_FALSE(d.triggered) << u_r;
    EXPECT_EQ(d.reason, "u_r_below_threshold") << u_r;
    EXPECT_EQ(d.action, Action::kExplore) << u_r;
    EXPECT_EQ(d.candidate_count, 0U) << u_r;
    EXPECT_FALSE(tp.policy.Revisiting());
    EXPECT_EQ(tp.policy.Revisits(), 0U);
  }
  World w;
  TestPolicy tp(TestOptions());
  const Decision& d = w.Decide(tp.policy, 1.0 + 1e-9);
  EXPECT_TRUE(d.triggered);
  EXPECT_EQ(d.action, Action::kRevisit);
  EXPECT_EQ(tp.policy.Revisits(), 1U);
}

TEST(PolicyOurs, TheNewestSubmapsAreNeverCandidates) {
  for (const std::size_t exclude : {1U, 2U, 4U, 6U}) {
    World w;
    PolicyOptions o = TestOptions();
    o.exclude_recent = exclude;
    o.revisit_candidates = 16;
    TestPolicy tp(o);
    const Decision& d = w.Decide(tp.policy, 2.0);
    std::set<std::uint32_t> got;
    for (std::size_t k = 0; k < d.candidate_count; ++k) got.insert(d.candidates[k].submap);
    std::set<std::uint32_t> want;
    for (std::uint32_t s = 0; s + exclude < 6; ++s) want.insert(s);
    EXPECT_EQ(got, want) << exclude;
    if (exclude == 6) {
      EXPECT_EQ(d.reason, "no_candidates");
      EXPECT_EQ(d.action, Action::kExplore);
      EXPECT_TRUE(d.triggered);
    }
  }
}

// A revisited submap is skipped for cooldown_submaps submaps; more candidates are fetched so
// that N remain; the cool-down expires.
TEST(PolicyOurs, CooledDownSubmapsAreSkippedUntilTheCoolDownExpires) {
  World w;
  PolicyOptions o = TestOptions();
  o.cooldown_submaps = 2;
  TestPolicy tp(o);
  const auto candidates = [](const Decision& d) {
    std::set<std::uint32_t> s;
    for (std::size_t k = 0; k < d.candidate_count; ++k) s.insert(d.candidates[k].submap);
    return s;
  };
  const Decision& a = w.Decide(tp.policy, 2.0);  // 6 submaps
  ASSERT_EQ(a.action, Action::kRevisit);
  const std::uint32_t x = a.candidates[static_cast<std::size_t>(a.chosen)].submap;
  const Decision& b = w.Decide(tp.policy, 0.5);  // ends it: skipped while submaps < 8
  EXPECT_EQ(b.ended, static_cast<std::int32_t>(x));
  EXPECT_EQ(b.ended_reason, "u_r_below_threshold");
  EXPECT_EQ(b.action, Action::kExplore);
  const Decision& c = w.Decide(tp.policy, 2.0);  // still 6 submaps
  EXPECT_EQ(c.candidate_count, 3U);              // of the four eligible, the three not cooling
  EXPECT_EQ(candidates(c).count(x), 0U);
  std::set<std::uint32_t> rest = {0, 1, 2, 3};
  rest.erase(x);
  EXPECT_EQ(candidates(c), rest);
  ASSERT_EQ(c.action, Action::kRevisit);
  const std::uint32_t y = c.candidates[static_cast<std::size_t>(c.chosen)].submap;
  w.Close(Base(0.2, -0.2, 1.5, 0), {6});
  (void)w.Decide(tp.policy, 0.5);  // 7 submaps: y skipped while submaps < 9
  w.Close(Base(0.2, 0.2, 1.5, 0), {7});
  const Decision& e = w.Decide(tp.policy, 2.0);  // 8 submaps: x is back, y is not
  EXPECT_EQ(candidates(e).count(x), 1U);
  EXPECT_EQ(candidates(e).count(y), 0U);
}

// A base pose within reached_m of the vehicle is already reached: never a candidate.
TEST(PolicyOurs, CandidatesAlreadyWithinReachAreSkipped) {
  for (const Method m : {Method::kOurs, Method::kRandomRevisit}) {
    World w;
    w.bases[2] = Base(0.5, 0.3, 1.5, 0);  // 0.58 m from the vehicle
    w.bases[0] = Base(0.0, 0.0, 1.5, 1);  // where the vehicle is
    PolicyOptions o = TestOptions(m);
    o.revisit_candidates = 16;
    TestPolicy tp(o);
    for (int i = 0; i < 3; ++i) {  // 1 and 3 (each then cooling down), then none
      const Decision& d = w.Decide(tp.policy, 2.0);
      if (i == 2) {
        EXPECT_EQ(d.reason, "no_candidates");
        EXPECT_EQ(d.action, Action::kExplore);
        break;
      }
      ASSERT_EQ(d.action, Action::kRevisit);
      for (std::size_t k = 0; k < d.candidate_count; ++k) {
        EXPECT_NE(d.candidates[k].submap, 0U);
        EXPECT_NE(d.candidates[k].submap, 2U);
      }
      tp.policy.OnLoopClosure(d.candidates[static_cast<std::size_t>(d.chosen)].submap);
    }
  }
}

TEST(PolicyOurs, UnreachableCandidatesAreSkippedAndCoolDown) {
  World w;
  w.bases[2] = Base(2.95, 0, 1.5, 0);  // in the wall: no collision-free path ends there
  TestPolicy tp(TestOptions());
  const Decision& d = w.Decide(tp.policy, 2.0);
  ASSERT_EQ(d.candidate_count, 3U);
  EXPECT_EQ(d.candidates[0].submap, 2U);
  EXPECT_FALSE(d.candidates[0].reachable);
  EXPECT_EQ(d.candidates[0].p_k, 0.0);
  double max_u = 0, max_gain = 0;
  for (std::size_t k = 1; k < 3; ++k) {
    EXPECT_TRUE(d.candidates[k].reachable);
    max_u = std::max(max_u, d.candidates[k].u_k);
    max_gain = std::max(max_gain, d.candidates[k].gain_k);
  }
  EXPECT_EQ(max_u, 1.0);  // normalised over the reachable ones only
  EXPECT_EQ(max_gain, 1.0);
  ASSERT_EQ(d.action, Action::kRevisit);
  EXPECT_NE(d.chosen, 0);
  (void)w.Decide(tp.policy, 0.5);
  const Decision& e = w.Decide(tp.policy, 2.0);  // the failed one cools down too
  for (std::size_t k = 0; k < e.candidate_count; ++k) EXPECT_NE(e.candidates[k].submap, 2U);

  World v;
  for (std::size_t s = 0; s < 4; ++s)
    v.bases[s] = Base(2.95, -1.0 + 0.5 * static_cast<double>(s), 1.5, 0);
  TestPolicy none(TestOptions());
  const Decision& f = v.Decide(none.policy, 2.0);
  EXPECT_TRUE(f.triggered);
  EXPECT_EQ(f.candidate_count, 3U);
  EXPECT_EQ(f.reason, "no_reachable_candidate");
  EXPECT_EQ(f.action, Action::kExplore);
  EXPECT_EQ(f.chosen, -1);
  EXPECT_FALSE(none.policy.Revisiting());
}

// Draws of random_revisit: a revisit is ended by a loop closure with its target and the next
// decision draws again.
std::vector<std::uint32_t> RandomDraws(std::uint64_t seed, std::size_t cooldown, int draws,
                                       World& w, std::vector<std::string_view>* reasons) {
  PolicyOptions o = TestOptions(Method::kRandomRevisit);
  o.seed = seed;
  o.cooldown_submaps = cooldown;
  TestPolicy tp(o);
  std::vector<std::uint32_t> out;
  for (int i = 0; i < draws; ++i) {
    const Decision& d = w.Decide(tp.policy, 2.0);
    if (reasons != nullptr) reasons->push_back(d.reason);
    if (d.action != Action::kRevisit) break;
    EXPECT_EQ(d.reason, "random_revisit");
    EXPECT_TRUE(d.triggered);
    const CandidateTerms& c = d.candidates[static_cast<std::size_t>(d.chosen)];
    EXPECT_EQ(static_cast<std::size_t>(d.chosen) + 1, d.candidate_count);  // the last draw
    EXPECT_TRUE(c.reachable);
    EXPECT_LT(c.submap, 4U);  // never one of the two newest
    EXPECT_EQ(c.glossy_score, 0.0);
    bool ok = false;
    const std::vector<PlanPose> path = RevisitPath(w, c.submap, &ok);
    EXPECT_TRUE(ok);
    EXPECT_DOUBLE_EQ(c.u_k_raw, HandUk(w, path, o));
    EXPECT_EQ(c.gain_raw, static_cast<double>(w.Planner().PathGain(path)));
    EXPECT_EQ(c.u_k, 1.0);
    out.push_back(c.submap);
    tp.policy.OnLoopClosure(c.submap);
  }
  return out;
}

TEST(PolicyRandomRevisit, DeterministicPerSeedDifferentAcrossSeedsEligibleOnly) {
  World w;
  const std::vector<std::uint32_t> a = RandomDraws(1, 0, 10, w, nullptr);
  const std::vector<std::uint32_t> b = RandomDraws(1, 0, 10, w, nullptr);
  EXPECT_EQ(a, b);
  ASSERT_EQ(a.size(), 10U);
  bool differs = false;
  std::set<std::uint32_t> seen(a.begin(), a.end());
  for (std::uint64_t seed : {2U, 3U, 4U}) {
    const std::vector<std::uint32_t> c = RandomDraws(seed, 0, 10, w, nullptr);
    differs = differs || c != a;
    seen.insert(c.begin(), c.end());
  }
  EXPECT_TRUE(differs);
  EXPECT_EQ(seen, (std::set<std::uint32_t>{0, 1, 2, 3}));
}

TEST(PolicyRandomRevisit, SkipsCooledDownAndUnreachableSubmaps) {
  World w;
  w.bases[1] = Base(2.95, 0, 1.5, 0);  // unreachable
  for (std::uint64_t seed : {1U, 2U, 3U, 4U, 5U}) {
    std::vector<std::string_view> reasons;
    const std::vector<std::uint32_t> a = RandomDraws(seed, 100, 5, w, &reasons);
    // Each of 0, 2 and 3 once (a revisited submap cools down), never 1; then nothing is left.
    EXPECT_EQ(std::multiset<std::uint32_t>(a.begin(), a.end()),
              (std::multiset<std::uint32_t>{0, 2, 3}))
        << seed;
    ASSERT_EQ(reasons.size(), 4U);
    EXPECT_TRUE(reasons.back() == "no_candidates" || reasons.back() == "no_reachable_candidate");
  }
}

// The baselines explore along the best branch whatever U_r is.
TEST(PolicyBaselines, NeverRevisitAndExploreAlongTheBestBranch) {
  for (const Method m : {Method::kNoRevisit, Method::kDeadReckoning}) {
    World w;
    TestPolicy tp(TestOptions(m));
    for (int step = 0; step < 3; ++step) {
      const Decision& d = w.Decide(tp.policy, 50.0);
      EXPECT_FALSE(d.triggered);
      EXPECT_EQ(d.reason, "method_never_revisits");
      ASSERT_EQ(d.action, Action::kExplore);
      EXPECT_EQ(d.candidate_count, 0U);
      ASSERT_GE(d.path.size(), 2U);
      // Root first, each pose the child of the one before, ending at a node of the best value.
      const std::span<const planning::TreeNode> nodes = w.Planner().Nodes();
      const auto node_of = [&](const PlanPose& p) {
        for (std::size_t i = 0; i < nodes.size(); ++i)
          if (SamePose(nodes[i].pose, p)) return static_cast<std::int32_t>(i);
        return std::int32_t{-1};
      };
      EXPECT_TRUE(SamePose(d.path[0], w.current));
      EXPECT_EQ(node_of(d.path[0]), w.Planner().Root());
      for (std::size_t i = 1; i < d.path.size(); ++i) {
        const std::int32_t n = node_of(d.path[i]);
        ASSERT_GE(n, 0);
        EXPECT_EQ(nodes[static_cast<std::size_t>(n)].parent, node_of(d.path[i - 1]));
      }
      const std::int32_t last = node_of(d.path.back());
      EXPECT_EQ(nodes[static_cast<std::size_t>(last)].value, d.nbv_value);
      for (const planning::TreeNode& n : nodes) {
        EXPECT_TRUE(n.dead || n.value <= d.nbv_value);
      }
      w.current = d.path[1];  // fly the first edge
      w.Close(Base(w.current.position.x(), w.current.position.y(), w.current.position.z(),
                   w.current.yaw_rad),
              {static_cast<std::uint32_t>((6 + step) % 8)});
    }
    EXPECT_EQ(tp.policy.Revisits(), 0U);
    EXPECT_FALSE(tp.policy.Revisiting());
  }
}

TEST(PolicyNextBestView, PathIsCutToMaxPathKeepingItsStart) {
  World full, cut;  // same map, same planner seed: the same tree
  PolicyOptions o = TestOptions();
  TestPolicy a(o);
  o.max_path = 2;
  TestPolicy b(o);
  const Decision& da = full.Decide(a.policy, 0.5);
  const Decision& db = cut.Decide(b.policy, 0.5);
  ASSERT_GT(da.path.size(), 2U);
  ASSERT_EQ(db.path.size(), 2U);
  EXPECT_TRUE(SamePose(db.path[0], da.path[0]));
  EXPECT_TRUE(SamePose(db.path[1], da.path[1]));
}

TEST(PolicyNextBestView, CompleteAndBlockedStarts) {
  planning::NbvOptions po = PlannerOptions();
  po.min_gain = 1e9;  // no branch is ever worth it
  po.max_iterations = 150;
  World w({{0, 1, 2}, {0}, {3, 4}, {0, 1}, {0, 5}, {0}}, po);
  TestPolicy tp(TestOptions());
  const Decision& d = w.Decide(tp.policy, 0.5);
  EXPECT_EQ(d.action, Action::kComplete);
  EXPECT_EQ(d.reason, "exploration_complete");
  EXPECT_TRUE(d.path.empty());
  w.current = {{2.95, 0, 1.5}, 0};  // the vehicle's box is in the wall
  const Decision& e = w.Decide(tp.policy, 0.5);
  EXPECT_EQ(e.action, Action::kHold);
  EXPECT_EQ(e.reason, "start_blocked");
  EXPECT_TRUE(e.path.empty());
  EXPECT_EQ(ActionName(Action::kExplore), "explore");
  EXPECT_EQ(ActionName(Action::kRevisit), "revisit");
  EXPECT_EQ(ActionName(Action::kComplete), "complete");
  EXPECT_EQ(ActionName(Action::kHold), "hold");
}

// Started, continued (new path from where the vehicle is), ended by reaching the target, by a
// loop closure with it, by U_r dropping, and by its path becoming blocked.
TEST(PolicyLifecycle, ContinueReachedLoopClosureUrDropAndBlocked) {
  World w;
  PolicyOptions o = TestOptions();
  o.cooldown_submaps = 100;
  TestPolicy tp(o);
  Policy& p = tp.policy;
  std::uint32_t next_word = 6;
  const auto close_here = [&] {
    w.Close(Base(w.current.position.x(), w.current.position.y(), w.current.position.z(),
                 w.current.yaw_rad),
            {next_word++ % 8});
  };
  const Decision& d1 = w.Decide(p, 2.0);
  ASSERT_EQ(d1.action, Action::kRevisit);
  const auto t1 = d1.candidates[static_cast<std::size_t>(d1.chosen)].submap;
  ASSERT_GE(d1.path.size(), 3U);
  // Half way: at the path's second waypoint (a tree node), still far from the target.
  w.current = d1.path[1];
  ASSERT_GT((w.current.position - w.bases[t1].t).norm(), o.reached_m);
  close_here();
  const std::uint64_t calls = w.Planner().Stats().calls;
  const Decision& d2 = w.Decide(p, 2.0);
  EXPECT_EQ(w.Planner().Stats().calls, calls + 1);  // the tree re-rooted at the vehicle
  EXPECT_TRUE(d2.continuing);
  EXPECT_EQ(d2.reason, "continuing_revisit");
  EXPECT_EQ(d2.action, Action::kRevisit);
  EXPECT_EQ(d2.ended, -1);
  ASSERT_EQ(d2.candidate_count, 1U);
  EXPECT_EQ(d2.candidates[0].submap, t1);
  EXPECT_EQ(d2.chosen, 0);
  bool ok = false;
  const std::vector<PlanPose> path = RevisitPath(w, t1, &ok);
  ASSERT_TRUE(ok);
  EXPECT_DOUBLE_EQ(d2.candidates[0].u_k_raw, HandUk(w, path, o));
  ASSERT_EQ(d2.path.size(), path.size());
  EXPECT_TRUE(SamePose(d2.path.front(), w.current));
  EXPECT_TRUE(SamePose(d2.path.back(), PlanPoseOf(w.bases[t1])));
  EXPECT_EQ(p.Revisits(), 1U);
  EXPECT_TRUE(p.Revisiting());

  // Reached: within reached_m of the target; a new revisit starts at once (U_r is still high),
  // not to the target just reached.
  w.current = d2.path.back();
  w.current.position.x() -= 0.5;
  close_here();
  const Decision& d3 = w.Decide(p, 2.0);
  EXPECT_EQ(d3.ended, static_cast<std::int32_t>(t1));
  EXPECT_EQ(d3.ended_reason, "target_reached");
  EXPECT_FALSE(d3.continuing);
  ASSERT_EQ(d3.action, Action::kRevisit);
  EXPECT_EQ(d3.reason, "revisit_chosen");
  for (std::size_t k = 0; k < d3.candidate_count; ++k) EXPECT_NE(d3.candidates[k].submap, t1);
  const auto t2 = d3.candidates[static_cast<std::size_t>(d3.chosen)].submap;
  EXPECT_EQ(p.Revisits(), 2U);

  // A loop closure with another submap does not end it; one with the target does.
  p.OnLoopClosure(t1);
  ASSERT_GT((w.current.position - w.bases[t2].t).norm(), o.reached_m);
  close_here();
  const Decision& d4 = w.Decide(p, 2.0);
  EXPECT_TRUE(d4.continuing);
  EXPECT_EQ(d4.candidates[0].submap, t2);
  p.OnLoopClosure(t2);
  EXPECT_TRUE(p.Revisiting());  // until the next decision
  close_here();
  const Decision& d5 = w.Decide(p, 2.0);
  EXPECT_EQ(d5.ended, static_cast<std::int32_t>(t2));
  EXPECT_EQ(d5.ended_reason, "loop_closure");
  ASSERT_EQ(d5.action, Action::kRevisit);
  const auto t3 = d5.candidates[static_cast<std::size_t>(d5.chosen)].submap;
  EXPECT_NE(t3, t1);
  EXPECT_NE(t3, t2);

  // U_r drops: the revisit ends and the vehicle explores.
  ASSERT_GT((w.current.position - w.bases[t3].t).norm(), o.reached_m);
  close_here();
  const Decision& d6 = w.Decide(p, 0.9);
  EXPECT_EQ(d6.ended, static_cast<std::int32_t>(t3));
  EXPECT_EQ(d6.ended_reason, "u_r_below_threshold");
  EXPECT_EQ(d6.reason, "u_r_below_threshold");
  EXPECT_EQ(d6.action, Action::kExplore);
  EXPECT_FALSE(p.Revisiting());
  EXPECT_EQ(p.Revisits(), 3U);

  // The target's path becomes blocked (its base estimate moved into the wall): failed.
  close_here();
  const Decision& d7 = w.Decide(p, 2.0);
  ASSERT_EQ(d7.action, Action::kRevisit);
  const auto t4 = d7.candidates[static_cast<std::size_t>(d7.chosen)].submap;
  w.bases[t4] = Base(2.95, 0, 1.5, 0);
  close_here();
  const Decision& d8 = w.Decide(p, 2.0);
  EXPECT_EQ(d8.ended, static_cast<std::int32_t>(t4));
  EXPECT_EQ(d8.ended_reason, "target_unreachable");
  EXPECT_FALSE(d8.continuing);
  for (std::size_t k = 0; k < d8.candidate_count; ++k) EXPECT_NE(d8.candidates[k].submap, t4);
}

// A revisit flies the target's sweep (first scan pose → base → closing scan pose) as one
// submap: the first path stops at the sweep's first pose (the vehicle waits there for the next
// submap), and from there the sweep is flown straight. After kWaitDecisions (2) decisions that
// did not get the vehicle there, the whole path is sent. The revisit ends when the last pose is
// reached in position and heading; a sweep pose reached with another heading does not count,
// and a continued revisit flies only the rest of the sweep.
TEST(PolicyLifecycle, ARevisitFliesTheTargetsSweepAndEndsAtItsEnd) {
  World w;
  const PolicyOptions o = TestOptions();
  TestPolicy tp(o);
  Policy& p = tp.policy;
  // In the base frame; the turn (±0.6 rad) keeps the poses apart in heading, as reached_m
  // (0.75 m) would not in position.
  const Sweep sweep{Base(-0.3, -0.1, 0, -0.6), Base(0.3, 0.1, 0, 0.6)};
  const auto sync = [&] { w.sweeps.assign(w.bases.size(), sweep); };
  const auto close_here = [&](std::uint32_t word) {
    w.Close(Base(w.current.position.x(), w.current.position.y(), w.current.position.z(),
                 w.current.yaw_rad),
            {word});
    sync();
  };
  const auto has = [](const Decision& d, const PlanPose& q) {
    return std::any_of(d.path.begin(), d.path.end(),
                       [&](const PlanPose& x) { return SamePose(x, q); });
  };
  sync();
  const Decision& d1 = w.Decide(p, 2.0);
  ASSERT_EQ(d1.action, Action::kRevisit);
  const auto t = d1.candidates[static_cast<std::size_t>(d1.chosen)].submap;
  const geometry::Pose3 b = w.bases[t];
  const PlanPose first = PlanPoseOf(b * sweep.first_in_base), base = PlanPoseOf(b),
                 last = PlanPoseOf(b * sweep.last_in_base);
  // Sent up to the sweep's first pose; scored on the whole path, through the sweep.
  ASSERT_GE(d1.path.size(), 2U);
  EXPECT_TRUE(SamePose(d1.path.back(), first));
  EXPECT_FALSE(has(d1, base));
  EXPECT_FALSE(has(d1, last));
  EXPECT_EQ(d1.candidates[static_cast<std::size_t>(d1.chosen)].path_poses, d1.path.size() + 2);

  // At the base pose: the last path stopped at the first pose, so the base does not count as
  // reached (nor is the first, 34° off in heading); once more up to the first pose.
  w.current = base;
  close_here(6);
  const Decision& d2 = w.Decide(p, 2.0);
  ASSERT_TRUE(d2.continuing);
  EXPECT_TRUE(SamePose(d2.path.back(), first));
  EXPECT_FALSE(has(d2, last));

  // Still not there after two decisions: the whole path, through the sweep.
  close_here(5);
  const Decision& d3 = w.Decide(p, 2.0);
  ASSERT_TRUE(d3.continuing);
  ASSERT_GE(d3.path.size(), 3U);
  const std::size_t n = d3.path.size();
  EXPECT_TRUE(SamePose(d3.path[n - 3], first));
  EXPECT_TRUE(SamePose(d3.path[n - 2], base));
  EXPECT_TRUE(SamePose(d3.path[n - 1], last));

  // At the first pose: straight through the rest of the sweep from where the vehicle is.
  w.current = first;
  close_here(4);
  const Decision& d4 = w.Decide(p, 2.0);
  ASSERT_TRUE(d4.continuing);
  ASSERT_EQ(d4.path.size(), 3U);
  EXPECT_TRUE(SamePose(d4.path[0], first));
  EXPECT_TRUE(SamePose(d4.path[1], base));
  EXPECT_TRUE(SamePose(d4.path[2], last));

  // At the base pose (0.2 m off, the heading 10° off): only base → last are left.
  w.current = {base.position + Eigen::Vector3d(0.2, 0, 0), base.yaw_rad + 10 * kDeg};
  close_here(7);
  const Decision& d5 = w.Decide(p, 2.0);
  ASSERT_TRUE(d5.continuing);
  EXPECT_EQ(d5.candidates[0].submap, t);
  ASSERT_EQ(d5.path.size(), 2U);
  EXPECT_TRUE(SamePose(d5.path.back(), last));
  EXPECT_FALSE(has(d5, first));

  // At the last pose's position facing away: still under way; facing it: the sweep is flown.
  w.current = {last.position, last.yaw_rad - 90 * kDeg};
  close_here(0);
  EXPECT_TRUE(w.Decide(p, 2.0).continuing);
  w.current = last;
  close_here(1);
  const Decision& d7 = w.Decide(p, 2.0);
  EXPECT_EQ(d7.ended, static_cast<std::int32_t>(t));
  EXPECT_EQ(d7.ended_reason, "target_reached");
}

// Decide allocates nothing of its own. Revisit decisions along the cached tree (free edges)
// allocate nothing at all; a decision that calls NbvPlanner::Plan allocates exactly what the
// same Plan call allocates on a twin planner (FCL's contact list on blocked samples).
// A back end that is behind (DecisionInputs::behind > 0): the decision holds without planning,
// and an ongoing revisit is neither ended nor counted again; it goes on at the next decision,
// which plans even if the back end is still behind (never two holds in a row).
TEST(PolicyLifecycle, BehindHoldsAndKeepsTheRevisit) {
  World w;
  PolicyOptions o = TestOptions();
  o.cooldown_submaps = 100;
  TestPolicy tp(o);
  Policy& p = tp.policy;
  const Decision& d1 = w.Decide(p, 2.0);
  ASSERT_EQ(d1.action, Action::kRevisit);
  const auto target = d1.candidates[static_cast<std::size_t>(d1.chosen)].submap;
  EXPECT_EQ(d1.behind, 0U);
  const std::uint64_t calls = w.Planner().Stats().calls;
  DecisionInputs in = w.Inputs(2.0);
  in.behind = 2;
  const Result<const Decision*> held = p.Decide(in, w.Planner(), w.scene.cc);
  ASSERT_TRUE(held.ok()) << held.status().c_str();
  const Decision& d2 = **held;
  EXPECT_EQ(d2.action, Action::kHold);
  EXPECT_EQ(d2.reason, "back_end_behind");
  EXPECT_EQ(d2.behind, 2U);
  EXPECT_TRUE(d2.path.empty());
  EXPECT_EQ(d2.chosen, -1);
  EXPECT_EQ(d2.ended, -1);
  EXPECT_EQ(w.Planner().Stats().calls, calls);  // nothing planned
  EXPECT_TRUE(p.Revisiting());
  EXPECT_EQ(p.Revisits(), 1U);
  // Still behind: this one plans, and the same revisit goes on.
  const Result<const Decision*> next = p.Decide(in, w.Planner(), w.scene.cc);
  ASSERT_TRUE(next.ok()) << next.status().c_str();
  const Decision& d3 = **next;
  EXPECT_EQ(d3.action, Action::kRevisit);
  EXPECT_TRUE(d3.continuing);
  EXPECT_EQ(d3.behind, 2U);
  ASSERT_EQ(d3.candidate_count, 1U);
  EXPECT_EQ(d3.candidates[0].submap, target);
  EXPECT_EQ(p.Revisits(), 1U);
  // And the next one, behind again, holds again.
  const Result<const Decision*> again = p.Decide(in, w.Planner(), w.scene.cc);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ((*again)->reason, "back_end_behind");
  EXPECT_TRUE(p.Revisiting());
  EXPECT_EQ(p.HeldBehind(), 2U);
}

TEST(Policy, DecideAllocatesNothing) {
  World w, twin;  // same map, same planner seed: the same trees
  TestPolicy ours(TestOptions());
  TestPolicy random(TestOptions(Method::kRandomRevisit));
  const DecisionInputs in = w.Inputs(2.0);
  bool all_ok = true;
  Action actions[2] = {};
  DecisionInputs moved = in;
  {
    glossy::testing::ScopedNoAllocation guard("Policy::Decide along the cached tree");
    Result<const Decision*> r = ours.policy.Decide(in, w.Planner(), w.scene.cc);  // 3 candidates
    all_ok = all_ok && r.ok();
    actions[0] = r.ok() ? r.value()->action : Action::kHold;
    if (r.ok() && r.value()->path.size() > 1) moved.current = r.value()->path[1];
    r = random.policy.Decide(in, w.Planner(), w.scene.cc);
    all_ok = all_ok && r.ok();
    actions[1] = r.ok() ? r.value()->action : Action::kHold;
  }
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(actions[0], Action::kRevisit);
  EXPECT_EQ(actions[1], Action::kRevisit);
  ASSERT_FALSE(SamePose(moved.current, in.current));
  // Continued from the path's second waypoint (the tree is re-rooted there by Plan), then
  // ended by U_r (next-best-view, Plan again).
  for (const double u_r : {2.0, 0.5}) {
    moved.u_r = u_r;
    std::uint64_t decide = 0, plan = 0;
    const Decision* d = nullptr;
    {
      alloc::ScopedAllocationCounter count;
      Result<const Decision*> r = ours.policy.Decide(moved, w.Planner(), w.scene.cc);
      decide = count.allocations();
      d = r.ok() ? r.value() : nullptr;
    }
    {
      alloc::ScopedAllocationCounter count;
      (void)twin.Planner().Plan(moved.current, twin.scene.cc);
      plan = count.allocations();
    }
    ASSERT_NE(d, nullptr);
    EXPECT_EQ(d->action, u_r > 1 ? Action::kRevisit : Action::kExplore);
    EXPECT_EQ(d->continuing, u_r > 1);
    EXPECT_EQ(decide, plan) << u_r;
    std::printf("U_r %.1f: Decide allocated %llu times, the same Plan call %llu times\n", u_r,
                static_cast<unsigned long long>(decide), static_cast<unsigned long long>(plan));
  }
}

TEST(Policy, InitRefusesBadOptionsAndDecideNeedsInit) {
  World w;
  Policy uninitialised;
  EXPECT_EQ(uninitialised.Decide(w.Inputs(2.0), w.Planner(), w.scene.cc).status().code(),
            ErrorCode::kFailedPrecondition);
  const auto init = [](const PolicyOptions& o) {
    std::vector<std::byte> memory(Policy::RequiredBytes(o));
    alloc::Arena arena(memory);
    Policy p;
    return p.Init(arena, o).code();
  };
  EXPECT_EQ(init(TestOptions()), ErrorCode::kOk);
  PolicyOptions o = TestOptions();
  o.revisit_candidates = Decision::kMaxCandidates + 1;
  EXPECT_EQ(init(o), ErrorCode::kInvalidArgument);
  o = TestOptions();
  o.revisit_candidates = 0;
  EXPECT_EQ(init(o), ErrorCode::kInvalidArgument);
  o = TestOptions();
  o.alpha = 1.5;
  EXPECT_EQ(init(o), ErrorCode::kInvalidArgument);
  o = TestOptions();
  o.virtual_odometry.reference_duration_s = 0;
  EXPECT_EQ(init(o), ErrorCode::kInvalidArgument);
  // RequiredBytes is enough.
  o = TestOptions();
  std::vector<std::byte> memory(Policy::RequiredBytes(o));
  alloc::Arena arena(memory);
  Policy p;
  EXPECT_TRUE(p.Init(arena, o).ok());
  EXPECT_LE(arena.used(), memory.size());
  // The method ours needs the index.
  TestPolicy tp(TestOptions());
  DecisionInputs in = w.Inputs(2.0);
  in.index = nullptr;
  EXPECT_EQ(tp.policy.Decide(in, w.Planner(), w.scene.cc).status().code(),
            ErrorCode::kInvalidArgument);
}

TEST(Policy, OptionsFromTheDefaultConfiguration) {
  const config::LoadResult r = config::LoadConfig({});
  ASSERT_TRUE(r.ok()) << r.Message();
  const config::Config& c = *r.config;
  const PolicyOptions o = PolicyOptionsFromConfig(c);
  EXPECT_EQ(o.method, Method::kOurs);
  EXPECT_EQ(o.revisit_candidates, 3U);
  EXPECT_EQ(o.allowed_d_opt, 0.001);  // calibrated (docs/policy.md)
  EXPECT_EQ(o.alpha, 0.6);
  EXPECT_EQ(o.exclude_recent, 2U);
  EXPECT_EQ(o.cooldown_submaps, 5U);
  EXPECT_EQ(o.reached_m, 0.75);
  EXPECT_DOUBLE_EQ(o.reached_rad, 20 * kDeg);
  EXPECT_EQ(o.virtual_odometry.odometry_xyh_variance, slam::Vec3(4.14e-3, 4.14e-3, 2.7e-5));
  EXPECT_EQ(o.virtual_odometry.absolute_zpr_variance, slam::Vec3(1e-5, 1e-8, 1e-8));
  EXPECT_EQ(o.virtual_odometry.virtual_velocity_mps, 0.5);
  EXPECT_DOUBLE_EQ(o.virtual_odometry.reference_duration_s, 100.0 / 10.0);
  EXPECT_EQ(o.max_submaps, 200U);
  EXPECT_EQ(o.max_path, static_cast<std::size_t>(hal::kMaxWaypoints));
  EXPECT_EQ(o.max_revisit_path, 2000U + kSweepPoses);
  EXPECT_EQ(o.seed, 1U);
  std::vector<std::byte> memory(Policy::RequiredBytes(o));
  alloc::Arena arena(memory);
  Policy p;
  EXPECT_TRUE(p.Init(arena, o).ok());
}
}  // namespace
}  // namespace glossy::policy
