// SPDX-License-Identifier: MIT
#include "alloc/fixed_vector.hpp"

#include <gtest/gtest.h>

#include <numeric>

#include "no_allocation.hpp"

namespace glossy::alloc {
namespace {

// A capacity-free signature: works for arena-backed and inline vectors alike.
int Sum(const FixedVector<int>& v) { return std::accumulate(v.begin(), v.end(), 0); }
void Fill(FixedVector<int>& v, int n) {
  for (int i = 0; i < n; ++i) (void)v.PushBack(i);
}

TEST(FixedVector, ArenaBackedRefusesGrowthPastCapacity) {
  alignas(16) std::byte region[256];
  Arena arena(region);
  FixedVector<int> v;
  ASSERT_TRUE(v.Init(arena, 5).ok());
  Fill(v, 7);
  EXPECT_EQ(v.size(), 5u);
  EXPECT_TRUE(v.full());
  EXPECT_EQ(v.Stats().overflows, 2u);
  EXPECT_EQ(Sum(v), 0 + 1 + 2 + 3 + 4);
  EXPECT_FALSE(v.Resize(6));
  v.PopBack();
  EXPECT_EQ(v.back(), 3);
  v.Clear();
  EXPECT_TRUE(v.empty());
  EXPECT_EQ(v.Stats().high_water, 5u);
}

TEST(FixedVector, InlineStorageThroughTheSameInterface) {
  InlineVector<int, 3> v;
  EXPECT_EQ(v.capacity(), 3u);
  Fill(v, 10);
  EXPECT_EQ(Sum(v), 3);
  ASSERT_TRUE(v.Resize(1));
  EXPECT_EQ(v.span().size(), 1u);
}

TEST(FixedVector, ResizeValueInitialises) {
  alignas(16) std::byte region[64];
  for (auto& b : region) b = std::byte{0xFF};
  Arena arena(region);
  FixedVector<int> v;
  ASSERT_TRUE(v.Init(arena, 4).ok());
  ASSERT_TRUE(v.Resize(4));
  for (int x : v) EXPECT_EQ(x, 0);
}

TEST(FixedVector, InitFromTooSmallArenaFails) {
  alignas(16) std::byte region[16];
  Arena arena(region);
  FixedVector<double> v;
  EXPECT_FALSE(v.Init(arena, 3).ok());
  EXPECT_EQ(v.capacity(), 0u);
  EXPECT_FALSE(v.PushBack(1.0));
}

TEST(FixedVector, PushDoesNotTouchTheHeap) {
  alignas(16) std::byte region[1024];
  Arena arena(region);
  FixedVector<int> v;
  ASSERT_TRUE(v.Init(arena, 100).ok());
  testing::ScopedNoAllocation guard("vector");
  Fill(v, 200);
}

}  // namespace
}  // namespace glossy::alloc
