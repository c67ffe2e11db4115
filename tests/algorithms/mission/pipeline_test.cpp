// SPDX-License-Identifier: MIT
// The mission pipeline on the simulator: it fits the memory plan it declares, the front end
// closes a submap every scans_per_submap scans without allocating, and the back end builds the
// pose graph of Eq. 3 (a prior, then per submap an XYH odometry and a ZPR factor) and plans.
#include "mission/pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "geometry/projections.hpp"
#include "hal/sonar_geometry.hpp"
#include "hal/truth.hpp"
#include "no_allocation.hpp"
#include "random_vocabulary.hpp"
#include "sim_support.hpp"

namespace glossy {
namespace {

struct Fixture {
  explicit Fixture(std::vector<std::string> sets)
      : config(testing::DefaultConfig(std::move(sets))),
        options(mission::PipelineOptionsFromConfig(config, testing::TankWorld().start_position)),
        vocabulary(glossy::testing::RandomVocabulary(config.saliency.dictionary_size)),
        sim(testing::TankWorld(), hal::sim::SimOptionsFromConfig(config)) {
    EXPECT_TRUE(mission::Pipeline::AddToPlan(options, plan).ok());
    const Status r = plan.Reserve(config.memory.budget_bytes, false);
    EXPECT_TRUE(r.ok()) << r.c_str();
    const Status s = pipeline.Init(options, plan, vocabulary);
    EXPECT_TRUE(s.ok()) << s.c_str();
    sim.SetTruthSink(&truth);
  }
  config::Config config;
  mission::PipelineOptions options;
  saliency::Vocabulary vocabulary;
  alloc::MemoryPlan plan;
  mission::Pipeline pipeline;
  hal::sim::SimHal sim;
  hal::LatestTruth truth;
};

class CountingSink final : public mission::EventSink {
 public:
  void OnSubmap(const mission::SubmapEvent& e) override { submaps.push_back(e); }
  void OnLoopAttempt(const mission::LoopAttempt&) override { ++attempts; }
  void OnDecision(const policy::Decision& d) override { actions.push_back(d.action); }
  std::vector<mission::SubmapEvent> submaps;
  int attempts = 0;
  std::vector<policy::Action> actions;
};

TEST(Pipeline, FitsTheLinesItDeclares) {
  Fixture f({});
  for (const alloc::MemoryPlanLine& line : f.plan.Report()) {
    if (line.heap) continue;
    EXPECT_LE(line.high_water, line.bytes) << line.name;
  }
}

TEST(Pipeline, FrontEndClosesSubmapsWithoutAllocatingAndTheBackEndBuildsEq3) {
  // The chain alone: with partial closures one of the later submaps closes a loop with the first
  // (docs/loop-closures.md §14), which would end the growth of U_r checked below; closures are
  // the loop closer's tests' and the missions'.
  Fixture f({"capacities.scans_per_submap=20", "loop_closure.partial_closures=false"});
  CountingSink sink;
  f.pipeline.SetEventSink(&sink);
  hal::SensorSample s;
  hal::SensorSource& sensors = f.sim;
  hal::CommandSink& commands = f.sim;
  bool started = false;
  std::uint32_t closed = 0;
  std::uint64_t scans = 0;
  std::vector<geometry::Pose3> true_bases;
  std::map<std::int64_t, geometry::Pose3> true_at;
  while (closed < 4) {
    ASSERT_EQ(sensors.Next(s, 0).outcome, hal::NextOutcome::kSample);
    bool submap_closed = false;
    const bool in_submap = std::holds_alternative<hal::SonarScan>(s) && f.pipeline.Ready();
    {
      testing::ScopedNoAllocation guard("front end");
      submap_closed = f.pipeline.OnSample(s);
    }
    if (in_submap) {
      // The truth at every scan; a submap's true base is the one at its base scan's stamp.
      ASSERT_TRUE(f.truth.Matches(std::get<hal::SonarScan>(s)));
      true_at[hal::StampOf(s)] = hal::ToPose3(f.truth.Scan().vehicle);
    }
    if (std::holds_alternative<hal::SonarScan>(s) && f.pipeline.Ready()) ++scans;
    if (!started && f.pipeline.Ready()) {
      started = true;
      ASSERT_TRUE(f.pipeline.StartPending());
      Result<mission::BackEndResult> b = f.pipeline.Start();
      ASSERT_TRUE(b.ok()) << b.status().c_str();
      ASSERT_TRUE(b->send);
      ASSERT_TRUE(commands.Send(b->command).ok());
    }
    if (!submap_closed) continue;
    ++closed;
    EXPECT_EQ(scans, 20u * closed);
    EXPECT_EQ(f.pipeline.Backlog(), 1u);
    Result<mission::BackEndResult> b = f.pipeline.RunBackEnd();
    EXPECT_EQ(f.pipeline.Backlog(), 0u);
    ASSERT_TRUE(b.ok()) << b.status().c_str();
    if (b->send) {
      EXPECT_GT(b->command.count, 0);
      ASSERT_TRUE(commands.Send(b->command).ok());
    }
  }
  for (const mission::SubmapRecord& r : f.pipeline.Records()) {
    const auto it = true_at.find(r.base_stamp_us);
    ASSERT_NE(it, true_at.end()) << "submap " << r.index << ": no scan at its base stamp";
    true_bases.push_back(it->second);
  }
  // Eq. 3: a prior on x_0, then an XYH odometry and a ZPR factor per submap.
  const slam::PoseGraph& g = f.pipeline.Graph();
  ASSERT_EQ(g.num_variables(), 4u);
  ASSERT_EQ(g.num_factors(), 7u);
  EXPECT_EQ(g.factor(0).type, slam::FactorType::kPrior);
  for (std::size_t i = 1; i < 7; i += 2) {
    EXPECT_EQ(g.factor(i).type, slam::FactorType::kOdometryXYH);
    EXPECT_EQ(g.factor(i + 1).type, slam::FactorType::kAbsoluteZPR);
  }
  ASSERT_EQ(sink.submaps.size(), 4u);
  ASSERT_EQ(true_bases.size(), 4u);
  for (std::uint32_t i = 0; i < 4; ++i) {
    const mission::SubmapRecord& r = f.pipeline.Records()[i];
    EXPECT_EQ(r.scans, 20u);
    EXPECT_GT(r.points.size(), 100u);
    // The simulator's noise is calibrated so that each submap's XYH odometry errs by Ψ (σ_xy
    // 6.4 cm per submap, however short): base i, the middle scan of submap i, lies i + ½
    // submaps from the start, so its estimate lies within 5 σ √(i + ½) of the truth
    // horizontally, and U_r grows submap after submap.
    const double sigma = std::sqrt(f.config.slam.odometry_xyh_variance[0]);
    EXPECT_LT((f.pipeline.Estimate(i).t - true_bases[i].t).head<2>().norm(),
              0.01 + 5 * sigma * std::sqrt(static_cast<double>(i) + 0.5))
        << "submap " << i << ": estimate " << f.pipeline.Estimate(i).t.transpose() << ", dr "
        << r.dr_base.t.transpose() << ", truth " << true_bases[i].t.transpose();
    if (i > 0) {
      EXPECT_GT(sink.submaps[i].u_r, sink.submaps[i - 1].u_r);
    }
  }
  // The first plan and one decision per submap.
  EXPECT_EQ(sink.actions.size(), 5u);
}

// The front end goes on while the back end is behind: closed submaps wait for it (at most
// queues.submap_depth, here 2), the scans after that are refused and the refused submap counted,
// and the decision for a submap with another one waiting behind it holds (no new path) so that
// the back end can catch up.
TEST(Pipeline, FrontEndGoesOnWhileTheBackEndIsBehind) {
  Fixture f({"capacities.scans_per_submap=20", "queues.submap_depth=2"});
  CountingSink sink;
  f.pipeline.SetEventSink(&sink);
  hal::SensorSample s;
  hal::SensorSource& sensors = f.sim;
  hal::CommandSink& commands = f.sim;
  bool started = false;
  std::uint32_t closed = 0;
  std::uint32_t refused_scans = 0;
  while (refused_scans < 30) {
    ASSERT_EQ(sensors.Next(s, 0).outcome, hal::NextOutcome::kSample);
    const bool closed_now = f.pipeline.OnSample(s);
    if (!started && f.pipeline.StartPending()) {
      started = true;
      Result<mission::BackEndResult> b = f.pipeline.Start();
      ASSERT_TRUE(b.ok()) << b.status().c_str();
      ASSERT_TRUE(commands.Send(b->command).ok());
    }
    closed += closed_now ? 1 : 0;
    if (closed == 2 && !closed_now && std::holds_alternative<hal::SonarScan>(s)) ++refused_scans;
  }
  EXPECT_EQ(f.pipeline.Submaps(), 2u);
  EXPECT_EQ(f.pipeline.Backlog(), 2u);
  EXPECT_EQ(f.pipeline.ScansInCurrent(), 0u);
  alloc::ResourceStats q = f.pipeline.SubmapQueue();
  EXPECT_EQ(q.capacity, 2u);
  EXPECT_EQ(q.used, 2u);
  EXPECT_EQ(q.high_water, 2u);
  EXPECT_EQ(q.overflows, 1u);  // one refused submap, however many of its scans
  EXPECT_EQ(f.pipeline.SubmapsRefused(), 1u);

  Result<mission::BackEndResult> b0 = f.pipeline.RunBackEnd();
  ASSERT_TRUE(b0.ok()) << b0.status().c_str();
  EXPECT_EQ(b0->action, policy::Action::kHold);
  EXPECT_FALSE(b0->send);
  EXPECT_EQ(f.pipeline.Policy().Last().reason, "back_end_behind");
  EXPECT_EQ(f.pipeline.Policy().Last().behind, 1u);
  EXPECT_EQ(f.pipeline.Policy().Last().at_submap, 1u);
  Result<mission::BackEndResult> b1 = f.pipeline.RunBackEnd();
  ASSERT_TRUE(b1.ok()) << b1.status().c_str();
  EXPECT_NE(b1->action, policy::Action::kHold);
  EXPECT_EQ(f.pipeline.Policy().Last().behind, 0u);
  EXPECT_EQ(f.pipeline.Policy().Last().at_submap, 2u);
  EXPECT_EQ(f.pipeline.Backlog(), 0u);
  EXPECT_EQ(f.pipeline.Estimated(), 2u);
  EXPECT_FALSE(f.pipeline.RunBackEnd().ok());  // nothing waits
  ASSERT_EQ(sink.actions.size(), 3u);          // the first plan and the two submaps
  EXPECT_EQ(sink.actions[1], policy::Action::kHold);

  // Caught up, the front end takes scans again: the next submap closes after 20 of them.
  std::uint32_t scans = 0;
  for (bool closed_now = false; !closed_now;) {
    ASSERT_EQ(sensors.Next(s, 0).outcome, hal::NextOutcome::kSample);
    closed_now = f.pipeline.OnSample(s);
    scans += std::holds_alternative<hal::SonarScan>(s) ? 1 : 0;
  }
  EXPECT_EQ(scans, 20u);
  EXPECT_EQ(f.pipeline.Submaps(), 3u);
  EXPECT_EQ(f.pipeline.SubmapQueue().high_water, 2u);
}

TEST(Pipeline, RefusesAVocabularyOfTheWrongSize) {
  const config::Config c = testing::DefaultConfig();
  const mission::PipelineOptions o = mission::PipelineOptionsFromConfig(c, {0, 0, 1});
  alloc::MemoryPlan plan;
  ASSERT_TRUE(mission::Pipeline::AddToPlan(o, plan).ok());
  ASSERT_TRUE(plan.Reserve(c.memory.budget_bytes, false).ok());
  const saliency::Vocabulary v = glossy::testing::RandomVocabulary(10);
  mission::Pipeline p;
  const Status s = p.Init(o, plan, v);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("saliency.dictionary_size"), std::string::npos)
      << s.c_str();
}

}  // namespace
}  // namespace glossy
