// SPDX-License-Identifier: MIT
#include "alloc/ring.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::alloc {
namespace {

// Pops everything, oldest first.
std::vector<int> Drain(Ring<int>& ring) {
  std::vector<int> out;
  int v = 0;
  while (ring.TryPop(v)) out.push_back(v);
  return out;
}

TEST(Ring, TryPushRejectsTheNewItemWhenFullAndCountsIt) {
  alignas(16) std::byte region[256];
  Arena arena(region);
  Ring<int> ring;
  ASSERT_TRUE(ring.Init(arena, 3).ok());
  EXPECT_TRUE(ring.TryPush(1));
  EXPECT_TRUE(ring.TryPush(2));
  EXPECT_TRUE(ring.TryPush(3));
  EXPECT_TRUE(ring.full());
  EXPECT_FALSE(ring.TryPush(4));
  EXPECT_FALSE(ring.TryPush(5));
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(Drain(ring), (std::vector<int>{1, 2, 3}));  // the rejected ones never entered
  const ResourceStats st = ring.Stats();
  EXPECT_EQ(st.capacity, 3u);
  EXPECT_EQ(st.used, 0u);
  EXPECT_EQ(st.high_water, 3u);
  EXPECT_EQ(st.overflows, 2u);
}

TEST(Ring, PushOverwriteDropsTheOldestAndCountsIt) {
  std::array<int, 3> storage{};
  Ring<int> ring;
  ASSERT_TRUE(ring.Init(std::span<int>(storage)).ok());
  for (int i = 1; i <= 3; ++i) EXPECT_TRUE(ring.PushOverwrite(i));
  EXPECT_FALSE(ring.PushOverwrite(4));  // 1 dropped
  EXPECT_FALSE(ring.PushOverwrite(5));  // 2 dropped
  EXPECT_EQ(ring.size(), 3u);
  EXPECT_EQ(ring.Front(), 3);
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(Drain(ring), (std::vector<int>{3, 4, 5}));
  EXPECT_EQ(ring.Stats().overflows, 2u);
  EXPECT_EQ(ring.Stats().high_water, 3u);
}

TEST(Ring, WrapsAroundItsStorageInOrder) {
  InlineRing<int, 4> ring;
  EXPECT_EQ(ring.capacity(), 4u);
  // Interleave pushes and pops so that the oldest slot walks round the storage many times.
  int next_in = 0, next_out = 0;
  for (int round = 0; round < 25; ++round) {
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(ring.TryPush(next_in++));
    for (int k = 0; k < 3; ++k) {
      ASSERT_FALSE(ring.empty());
      EXPECT_EQ(ring.Front(), next_out++);
      ring.Pop();
    }
  }
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.dropped(), 0u);
  EXPECT_EQ(ring.high_water(), 3u);
  // Overwrite across the wrap point: the newest four survive.
  for (int i = 0; i < 10; ++i) (void)ring.PushOverwrite(100 + i);
  EXPECT_EQ(Drain(ring), (std::vector<int>{106, 107, 108, 109}));
  EXPECT_EQ(ring.dropped(), 6u);
}

TEST(Ring, CapacityOneWorksWithBothPolicies) {
  InlineRing<int, 1> ring;
  EXPECT_TRUE(ring.TryPush(7));
  EXPECT_FALSE(ring.TryPush(8));
  EXPECT_EQ(ring.Front(), 7);
  EXPECT_FALSE(ring.PushOverwrite(9));
  EXPECT_EQ(ring.Front(), 9);
  EXPECT_EQ(ring.dropped(), 2u);
  ring.Clear();
  EXPECT_TRUE(ring.empty());
  EXPECT_EQ(ring.Stats().high_water, 1u);
}

TEST(Ring, InitErrorsAreValues) {
  alignas(16) std::byte region[32];
  Arena arena(region);
  Ring<double> ring;
  EXPECT_FALSE(ring.TryPush(1.0));  // no storage yet: refused and counted
  EXPECT_FALSE(ring.PushOverwrite(1.0));
  EXPECT_EQ(ring.dropped(), 2u);
  EXPECT_EQ(ring.Init(arena, 0).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ring.Init(arena, 100).code(), ErrorCode::kOutOfMemory);  // 800 B > 32 B
  ASSERT_TRUE(ring.Init(arena, 2).ok());
  EXPECT_EQ(ring.Init(arena, 2).code(), ErrorCode::kFailedPrecondition);
}

TEST(Ring, RequiredBytesIsEnoughFromAnyArenaOffset) {
  struct alignas(16) Item {
    double a = 0, b = 0, c = 0;
  };
  constexpr std::size_t kCapacity = 5;
  for (std::size_t skew = 0; skew < 16; ++skew) {
    alignas(16) std::byte region[Ring<Item>::RequiredBytes(kCapacity) + 16];
    Arena arena(
        std::span<std::byte>(region).subspan(0, skew + Ring<Item>::RequiredBytes(kCapacity)));
    ASSERT_TRUE(arena.Allocate(skew, 1).ok());
    Ring<Item> ring;
    EXPECT_TRUE(ring.Init(arena, kCapacity).ok()) << "skew " << skew;
  }
}

TEST(Ring, PushAndPopNeverAllocate) {
  alignas(16) std::byte region[1024];
  Arena arena(region);
  Ring<std::array<double, 8>> ring;
  ASSERT_TRUE(ring.Init(arena, 4).ok());
  std::array<double, 8> item{};
  {
    testing::ScopedNoAllocation no_alloc("ring push/pop");
    for (int i = 0; i < 100; ++i) {
      item[0] = i;
      (void)ring.TryPush(item);
      (void)ring.PushOverwrite(item);
      if (i % 3 == 0) (void)ring.TryPop(item);
    }
    (void)ring.Stats();
  }
  EXPECT_EQ(ring.size(), 3u);  // full after each overwrite, one popped at i = 99
  EXPECT_GT(ring.dropped(), 0u);
}

}  // namespace
}  // namespace glossy::alloc
