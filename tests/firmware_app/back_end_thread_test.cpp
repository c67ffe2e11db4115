// SPDX-License-Identifier: MIT
// glossyd's back-end thread: posted work runs on it while the poster goes on, WaitIdle returns
// once everything posted has run, Stop lets the running work finish and joins; and the mission
// pipeline split across the two threads (the front end taking scans while the back end works on
// the submaps it closed), which is what ThreadSanitizer checks in CI.
#include "firmware_app/back_end_thread.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <random>
#include <thread>
#include <vector>

#include "alloc/memory_plan.hpp"
#include "hal/sim/sim_hal.hpp"
#include "mission/pipeline.hpp"
#include "random_vocabulary.hpp"
#include "sim_support.hpp"
#include "status/snapshot.hpp"

namespace glossy::firmware_app {
namespace {

// Counts its runs and the thread they ran on; a run can be held at a gate.
class CountingWork final : public BackEndThread::Work {
 public:
  void RunDue() noexcept override {
    ran_on = std::this_thread::get_id();
    entered.store(true, std::memory_order_release);
    while (hold.load(std::memory_order_acquire)) std::this_thread::yield();
    seen_value = value;  // written by the poster before Post
    runs.fetch_add(1, std::memory_order_acq_rel);
  }
  std::atomic<bool> hold{false}, entered{false};
  std::atomic<int> runs{0};
  std::thread::id ran_on;
  int value = 0, seen_value = 0;
};

TEST(BackEndThread, PostedWorkRunsOnTheThreadAndWaitIdleWaitsForIt) {
  CountingWork w;
  BackEndThread t;
  ASSERT_TRUE(t.Start(w, true).ok());
  EXPECT_FALSE(t.Start(w, true).ok());  // once
  w.value = 42;
  t.Post();
  t.WaitIdle();
  EXPECT_GE(w.runs.load(), 1);
  EXPECT_EQ(w.seen_value, 42);
  EXPECT_NE(w.ran_on, std::this_thread::get_id());
  t.Stop();
  t.Stop();  // idempotent
}

TEST(BackEndThread, ThePosterGoesOnWhileTheWorkRuns) {
  CountingWork w;
  BackEndThread t;
  ASSERT_TRUE(t.Start(w, true).ok());
  w.hold.store(true);
  t.Post();
  // The work is held: Post returned, and more posts do not block either.
  for (int i = 0; i < 100; ++i) t.Post();
  EXPECT_EQ(w.runs.load(), 0);
  w.hold.store(false);
  t.WaitIdle();
  // Posts that came before or during a run are covered by a run after them (RunDue does all
  // that is due): at least one run, at most one per post.
  EXPECT_GE(w.runs.load(), 1);
  EXPECT_LE(w.runs.load(), 101);
}

TEST(BackEndThread, StopLetsTheRunningWorkFinishAndJoins) {
  CountingWork w;
  BackEndThread t;
  ASSERT_TRUE(t.Start(w, true).ok());
  w.hold.store(true);
  t.Post();
  while (!w.entered.load(std::memory_order_acquire)) std::this_thread::yield();
  std::thread releaser([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_TRUE(t.Stopping());
    w.hold.store(false);
  });
  t.Stop();  // waits for the held run
  releaser.join();
  EXPECT_EQ(w.runs.load(), 1);
  t.Post();  // after Stop: nothing runs, nothing waits
  t.WaitIdle();
  EXPECT_EQ(w.runs.load(), 1);
}

TEST(BackEndThread, InlineRunsOnThePostersThread) {
  CountingWork w;
  BackEndThread t;
  ASSERT_TRUE(t.Start(w, false).ok());
  t.Post();
  EXPECT_EQ(w.runs.load(), 1);
  EXPECT_EQ(w.ran_on, std::this_thread::get_id());
  t.WaitIdle();
}

// The pipeline's back end on the thread, the front end on this one, nothing waiting for the
// other: the simulator's samples as fast as they come, submaps of 20 scans.
class PipelineBackEnd final : public BackEndThread::Work {
 public:
  PipelineBackEnd(mission::Pipeline& p, BackEndThread& t) : p_(p), t_(t) {}
  void RunDue() noexcept override {
    while (!t_.Stopping()) {
      if (p_.StartPending()) {
        const Result<mission::BackEndResult> b = p_.Start();
        if (!b.ok()) errors.fetch_add(1);
        continue;
      }
      if (p_.Backlog() == 0) return;
      const Result<mission::BackEndResult> b = p_.RunBackEnd();
      if (!b.ok()) errors.fetch_add(1);
      p_.FillSnapshot(snapshot);  // the back end's part of the status, on its thread
      p_.FillHistory(history);
      processed.fetch_add(1);
    }
  }
  std::atomic<int> errors{0}, processed{0};
  status::Snapshot snapshot;
  status::History history;

 private:
  mission::Pipeline& p_;
  BackEndThread& t_;
};

TEST(BackEndThread, PipelineFrontEndGoesOnWhileTheBackEndWorks) {
  const config::Config c =
      glossy::testing::DefaultConfig({"capacities.scans_per_submap=20", "queues.submap_depth=2"});
  const mission::PipelineOptions o =
      mission::PipelineOptionsFromConfig(c, glossy::testing::TankWorld().start_position);
  const saliency::Vocabulary vocabulary =
      glossy::testing::RandomVocabulary(c.saliency.dictionary_size);
  alloc::MemoryPlan plan;
  ASSERT_TRUE(mission::Pipeline::AddToPlan(o, plan).ok());
  ASSERT_TRUE(plan.Reserve(c.memory.budget_bytes, false).ok());
  auto pipeline = std::make_unique<mission::Pipeline>();
  ASSERT_TRUE(pipeline->Init(o, plan, vocabulary).ok());
  hal::sim::SimHal sim(glossy::testing::TankWorld(), hal::sim::SimOptionsFromConfig(c));
  BackEndThread t;
  auto work = std::make_unique<PipelineBackEnd>(*pipeline, t);
  ASSERT_TRUE(t.Start(*work, true).ok());
  status::Snapshot progress;
  hal::SensorSample s;
  std::uint64_t scans = 0;
  bool start_posted = false;
  // 8 submaps' worth of scans; the front end never waits (refused scans are counted).
  while (scans < 8 * 20) {
    ASSERT_EQ(sim.Next(s, 0).outcome, hal::NextOutcome::kSample);
    const bool closed = pipeline->OnSample(s);
    if (std::holds_alternative<hal::SonarScan>(s) && pipeline->Ready()) ++scans;
    pipeline->FillProgress(progress);  // the front end's part of the status
    (void)pipeline->SubmapQueue();
    if (closed || (!start_posted && pipeline->StartPending())) {
      start_posted = true;
      t.Post();
    }
  }
  t.WaitIdle();
  t.Stop();
  EXPECT_EQ(work->errors.load(), 0);
  const std::uint32_t closed = pipeline->Submaps();
  EXPECT_GE(closed, 1u);
  EXPECT_EQ(pipeline->Processed(), closed);
  EXPECT_EQ(pipeline->Estimated(), closed);
  EXPECT_EQ(static_cast<std::uint32_t>(work->processed.load()), closed);
  // The first two submaps close whatever the back end does (the queue holds two); the scans
  // that did not go into a submap were refused, their submaps counted.
  EXPECT_GE(closed, 2u);
  EXPECT_LE(closed * 20 + pipeline->ScansInCurrent(), scans);
  if (closed * 20 + pipeline->ScansInCurrent() < scans) {
    EXPECT_GE(pipeline->SubmapsRefused(), 1u);
  }
  EXPECT_LE(pipeline->SubmapQueue().high_water, 2u);
  EXPECT_EQ(progress.mission.submaps, closed);
}

}  // namespace
}  // namespace glossy::firmware_app
