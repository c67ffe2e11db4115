// SPDX-License-Identifier: MIT
#include "alloc/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::alloc {
namespace {

struct Item {
  std::uint64_t seq = 0;
  std::uint64_t check = 0;  // seq * a constant: a torn copy would break the pair
};

constexpr std::uint64_t kCheck = 0x9E3779B97F4A7C15ull;

class Queue {
 public:
  explicit Queue(std::size_t capacity) : region_(SpscQueue<Item>::RequiredBytes(capacity)) {
    arena_.Init(region_);
    EXPECT_TRUE(q.Init(arena_, capacity).ok());
  }
  SpscQueue<Item> q;

 private:
  std::vector<std::byte> region_;
  Arena arena_;
};

TEST(SpscQueue, FifoWithinCapacity) {
  Queue queue(4);
  auto& q = queue.q;
  EXPECT_EQ(q.capacity(), 4u);
  for (std::uint64_t i = 1; i <= 4; ++i) ASSERT_TRUE(q.TryPush({i, i * kCheck}));
  EXPECT_EQ(q.size(), 4u);
  EXPECT_FALSE(q.TryPush({5, 0})) << "full: TryPush rejects the new item";
  EXPECT_EQ(q.dropped(), 1u);
  Item out;
  for (std::uint64_t i = 1; i <= 4; ++i) {
    ASSERT_TRUE(q.TryPop(out));
    EXPECT_EQ(out.seq, i);
  }
  EXPECT_FALSE(q.TryPop(out));
  EXPECT_EQ(q.high_water(), 4u);
  EXPECT_EQ(q.size(), 0u);
}

TEST(SpscQueue, PushOverwriteDropsTheOldest) {
  Queue queue(3);
  auto& q = queue.q;
  for (std::uint64_t i = 1; i <= 5; ++i) q.PushOverwrite({i, i * kCheck});
  EXPECT_EQ(q.dropped(), 2u);
  EXPECT_EQ(q.size(), 3u);
  Item out;
  for (std::uint64_t want : {3u, 4u, 5u}) {
    ASSERT_TRUE(q.TryPop(out));
    EXPECT_EQ(out.seq, want);
  }
  EXPECT_FALSE(q.TryPop(out));
}

TEST(SpscQueue, NonPowerOfTwoCapacityWrapsCorrectly) {
  Queue queue(5);
  auto& q = queue.q;
  Item out;
  std::uint64_t next_pop = 1;
  for (std::uint64_t i = 1; i <= 1000; ++i) {
    ASSERT_TRUE(q.TryPush({i, i * kCheck}));
    if (i % 3 != 0) {
      ASSERT_TRUE(q.TryPop(out));
      ASSERT_EQ(out.seq, next_pop++);
    }
    while (q.size() >= 4) {
      ASSERT_TRUE(q.TryPop(out));
      ASSERT_EQ(out.seq, next_pop++);
    }
  }
}

TEST(SpscQueue, InitRejectsZeroCapacityAndSmallArenas) {
  std::byte small[16];
  Arena arena(small);
  SpscQueue<Item> q;
  EXPECT_FALSE(q.Init(arena, 0).ok());
  EXPECT_FALSE(q.Init(arena, 100).ok());
  EXPECT_EQ(q.capacity(), 0u);
}

TEST(SpscQueue, PushAndPopDoNotTouchTheHeap) {
  Queue queue(8);
  auto& q = queue.q;
  Item out;
  testing::ScopedNoAllocation guard("queue");
  for (std::uint64_t i = 0; i < 100; ++i) {
    (void)q.TryPush({i, 0});
    q.PushOverwrite({i, 0});
    (void)q.TryPop(out);
  }
}

// Stress: a producer and a consumer thread, 2^20 items. Returns what the consumer saw.
struct StressResult {
  std::vector<std::uint64_t> received;
  std::uint64_t producer_drops = 0;  // as counted by the producer itself
  std::uint64_t queue_dropped = 0;
  std::uint64_t popped_while_producing = 0;  // shows the two threads really overlapped
  bool torn = false;
};

StressResult Stress(OverflowPolicy policy, std::size_t capacity, std::uint64_t items) {
  Queue queue(capacity);
  auto& q = queue.q;
  StressResult r;
  r.received.reserve(items);
  std::atomic<bool> done{false};
  std::atomic<bool> consumer_ready{false};
  std::atomic<std::size_t> pops{0};
  std::thread consumer([&] {
    Item it;
    consumer_ready.store(true, std::memory_order_release);
    for (;;) {
      if (q.TryPop(it)) {
        if (it.check != it.seq * kCheck) r.torn = true;
        r.received.push_back(it.seq);
        if (!done.load(std::memory_order_relaxed)) ++r.popped_while_producing;
        pops.store(r.received.size(), std::memory_order_release);
      } else if (done.load(std::memory_order_acquire)) {
        // Drain what the producer published before it finished.
        while (q.TryPop(it)) {
          if (it.check != it.seq * kCheck) r.torn = true;
          r.received.push_back(it.seq);
        }
        return;
      }
    }
  });
  while (!consumer_ready.load(std::memory_order_acquire)) std::this_thread::yield();
  for (std::uint64_t i = 1; i <= items; ++i) {
    const Item it{i, i * kCheck};
    if (policy == OverflowPolicy::kRejectNew) {
      if (!q.TryPush(it)) ++r.producer_drops;
    } else {
      if (!q.PushOverwrite(it)) ++r.producer_drops;
    }
    // Once the queue has filled, wait for the consumer's first pop so that the threads are
    // known to overlap even on a loaded machine; then give way now and then.
    if (i == capacity) {
      while (pops.load(std::memory_order_acquire) == 0) std::this_thread::yield();
    } else if (i % 4096 == 0) {
      std::this_thread::yield();
    }
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  r.queue_dropped = q.dropped();
  return r;
}

TEST(SpscQueueStress, TryPushLosesNothingAndCountsRejectsExactly) {
  constexpr std::uint64_t kItems = 1 << 20;
  const StressResult r = Stress(OverflowPolicy::kRejectNew, 64, kItems);
  EXPECT_FALSE(r.torn);
  EXPECT_EQ(r.queue_dropped, r.producer_drops);
  EXPECT_EQ(r.received.size() + r.producer_drops, kItems) << "every item delivered or counted";
  EXPECT_GT(r.popped_while_producing, 0u) << "the consumer never ran concurrently";
  for (std::size_t i = 1; i < r.received.size(); ++i) {
    ASSERT_LT(r.received[i - 1], r.received[i]) << "duplicate or reordering at " << i;
  }
  // The rejected items are exactly the ones missing.
  std::uint64_t missing = 0, expected = 1;
  for (std::uint64_t seq : r.received) {
    missing += seq - expected;
    expected = seq + 1;
  }
  missing += kItems + 1 - expected;
  EXPECT_EQ(missing, r.producer_drops);
}

TEST(SpscQueueStress, PushOverwriteDeliversAnIncreasingSubsequenceAndCountsDrops) {
  constexpr std::uint64_t kItems = 1 << 20;
  const StressResult r = Stress(OverflowPolicy::kDropOldest, 16, kItems);
  EXPECT_FALSE(r.torn);
  EXPECT_EQ(r.queue_dropped, r.producer_drops);
  EXPECT_EQ(r.received.size() + r.queue_dropped, kItems) << "every item delivered or counted";
  EXPECT_GT(r.popped_while_producing, 0u) << "the consumer never ran concurrently";
  for (std::size_t i = 1; i < r.received.size(); ++i) {
    ASSERT_LT(r.received[i - 1], r.received[i]) << "not strictly increasing at " << i;
  }
  ASSERT_FALSE(r.received.empty());
  EXPECT_EQ(r.received.back(), kItems) << "the newest item is never the one dropped";
}

TEST(SpscQueueStress, TinyQueueUnderOverwrite) {
  // Capacity 1 makes producer and consumer meet on the same slot constantly.
  // (Run with GLOSSY_SANITIZE=thread in CI, which checks these runs for data races.)
  constexpr std::uint64_t kItems = 1 << 18;
  const StressResult r = Stress(OverflowPolicy::kDropOldest, 1, kItems);
  EXPECT_FALSE(r.torn);
  EXPECT_EQ(r.received.size() + r.queue_dropped, kItems);
  for (std::size_t i = 1; i < r.received.size(); ++i) ASSERT_LT(r.received[i - 1], r.received[i]);
}

}  // namespace
}  // namespace glossy::alloc
