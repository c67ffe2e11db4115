// SPDX-License-Identifier: MIT
// The status publisher: readers never see a torn snapshot, the writer never waits, nothing
// allocates. Also built and run under ThreadSanitizer in CI.
#include "status/publisher.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "no_allocation.hpp"
#include "status/snapshot.hpp"

namespace glossy::status {
namespace {

// Fills fields from the first to the last word of the snapshot with `k`, so a torn copy (part
// of one publish, part of another) shows as fields that disagree.
Snapshot Stamped(std::uint64_t k) {
  Snapshot s;
  s.version = k;
  s.mission.scans = k;
  s.mission.elapsed_s = static_cast<double>(k);
  s.uncertainty.u_r = static_cast<double>(k);
  s.decision.at_submap = static_cast<std::uint32_t>(k);
  s.loop_closures.accepted = k;
  s.map.known_voxels = k;
  s.memory.back().stats.used = k;
  s.queues.back().stats.high_water = k;
  s.stages.back().runs = k;
  s.streams.back().accepted = k;
  s.streams.back().rejected.back().count = k;
  return s;
}

bool Consistent(const Snapshot& s) {
  const std::uint64_t k = s.version;
  return s.mission.scans == k && s.mission.elapsed_s == static_cast<double>(k) &&
         s.uncertainty.u_r == static_cast<double>(k) &&
         s.decision.at_submap == static_cast<std::uint32_t>(k) && s.loop_closures.accepted == k &&
         s.map.known_voxels == k && s.memory.back().stats.used == k &&
         s.queues.back().stats.high_water == k && s.stages.back().runs == k &&
         s.streams.back().accepted == k && s.streams.back().rejected.back().count == k;
}

TEST(Publisher, NothingToReadBeforeTheFirstPublish) {
  Publisher<Snapshot> p;
  Snapshot s = Stamped(7);
  EXPECT_FALSE(p.TryRead(s));
  EXPECT_EQ(s.version, 7u);  // unchanged
  p.Publish(Stamped(3));
  ASSERT_TRUE(p.TryRead(s));
  EXPECT_EQ(s.version, 3u);
  EXPECT_TRUE(Consistent(s));
  EXPECT_EQ(p.publishes(), 1u);
}

TEST(Publisher, PublishAndReadAllocateNothing) {
  static Publisher<Snapshot> p;  // ~10 KB: not on the test's stack twice
  static Snapshot in = Stamped(1), out;
  testing::ScopedNoAllocation guard("publish and read");
  p.Publish(in);
  EXPECT_TRUE(p.TryRead(out));
}

// One writer publishing as fast as it can against three readers: every copy a reader gets is
// one whole publish, and versions a reader sees never go backwards.
TEST(Publisher, ReadersNeverSeeATornSnapshot) {
  static Publisher<Snapshot> p;
  constexpr std::uint64_t kPublishes = 20'000;
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> torn{0}, backwards{0}, reads{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&] {
      Snapshot s;
      std::uint64_t last = 0;
      // Until the writer is done, and once more after (a reader scheduled late still reads).
      for (bool more = true; more;) {
        more = !done.load(std::memory_order_acquire);
        if (!p.TryRead(s)) continue;
        reads.fetch_add(1, std::memory_order_relaxed);
        if (!Consistent(s)) torn.fetch_add(1, std::memory_order_relaxed);
        if (s.version < last) backwards.fetch_add(1, std::memory_order_relaxed);
        last = s.version;
      }
    });
  }
  for (std::uint64_t k = 1; k <= kPublishes; ++k) p.Publish(Stamped(k));
  done.store(true, std::memory_order_release);
  for (std::thread& t : readers) t.join();
  EXPECT_EQ(torn.load(), 0u);
  EXPECT_EQ(backwards.load(), 0u);
  EXPECT_GT(reads.load(), 0u);
  Snapshot last;
  ASSERT_TRUE(p.TryRead(last));
  EXPECT_EQ(last.version, kPublishes);
  std::printf("%llu reads, %llu retried attempts over %llu publishes\n",
              static_cast<unsigned long long>(reads.load()),
              static_cast<unsigned long long>(p.read_retries()),
              static_cast<unsigned long long>(kPublishes));
}

TEST(Snapshot, NamesAreCutNotOverrun) {
  Name n;
  n.Set("slam.graph");
  EXPECT_EQ(n.view(), "slam.graph");
  n.Set(std::string(100, 'x'));
  EXPECT_EQ(n.view().size(), Name::kCapacity);
  n.Set("");
  EXPECT_EQ(n.view(), "");
  EXPECT_EQ(ModeName(Mode::kRevisit), "revisit");
}

}  // namespace
}  // namespace glossy::status
