// SPDX-License-Identifier: MIT
#include "alloc/pool.hpp"

#include <gtest/gtest.h>

#include <set>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::alloc {
namespace {

struct Tracked {
  static inline int live = 0;
  explicit Tracked(int v) : value(v) { ++live; }
  ~Tracked() { --live; }
  int value;
};

class PoolTest : public ::testing::Test {
 protected:
  alignas(64) std::byte region_[4096];
  Arena arena_{region_};
};

TEST_F(PoolTest, AcquireUntilExhaustedThenCounts) {
  Pool<Tracked> pool;
  ASSERT_TRUE(pool.Init(arena_, 4).ok());
  std::vector<Tracked*> out;
  for (int i = 0; i < 4; ++i) {
    Tracked* t = pool.Acquire(i);
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->value, i);
    out.push_back(t);
  }
  EXPECT_EQ(Tracked::live, 4);
  EXPECT_EQ(pool.Acquire(99), nullptr);
  EXPECT_EQ(pool.Acquire(99), nullptr);
  EXPECT_EQ(pool.exhausted(), 2u);
  EXPECT_EQ(pool.in_use(), 4u);
  EXPECT_EQ(pool.high_water(), 4u);
  for (Tracked* t : out) ASSERT_TRUE(pool.Release(t).ok());
  EXPECT_EQ(Tracked::live, 0) << "Release runs the destructor";
  EXPECT_EQ(pool.in_use(), 0u);
  EXPECT_EQ(pool.high_water(), 4u);
}

TEST_F(PoolTest, ReleasedBlocksAreReusedLastInFirstOut) {
  Pool<Tracked> pool;
  ASSERT_TRUE(pool.Init(arena_, 3).ok());
  Tracked* a = pool.Acquire(1);
  Tracked* b = pool.Acquire(2);
  ASSERT_TRUE(pool.Release(a).ok());
  Tracked* c = pool.Acquire(3);
  EXPECT_EQ(c, a) << "the most recently freed block comes back first";
  ASSERT_TRUE(pool.Release(b).ok());
  ASSERT_TRUE(pool.Release(c).ok());
  // Over many cycles only the 3 blocks are ever used.
  std::set<Tracked*> seen;
  for (int i = 0; i < 100; ++i) {
    Tracked* t = pool.Acquire(i);
    seen.insert(t);
    ASSERT_TRUE(pool.Release(t).ok());
  }
  EXPECT_LE(seen.size(), 3u);
}

TEST_F(PoolTest, DoubleAndForeignReleaseAreRefused) {
  Pool<Tracked> pool;
  ASSERT_TRUE(pool.Init(arena_, 2).ok());
  Tracked* a = pool.Acquire(1);
  ASSERT_TRUE(pool.Release(a).ok());
  EXPECT_FALSE(pool.Release(a).ok()) << "double release";
  Tracked outside(5);
  EXPECT_FALSE(pool.Release(&outside).ok()) << "foreign pointer";
  EXPECT_FALSE(
      pool.Release(reinterpret_cast<Tracked*>(reinterpret_cast<char*>(pool.Acquire(2)) + 1)).ok())
      << "misaligned pointer into the pool";
  // The free list is intact: both blocks can still be acquired exactly once.
  EXPECT_NE(pool.Acquire(3), nullptr);
  EXPECT_EQ(pool.Acquire(4), nullptr);
}

TEST_F(PoolTest, InitFailsCleanlyWhenTheArenaIsTooSmall) {
  Pool<Tracked> pool;
  Status s = pool.Init(arena_, 100000);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(pool.capacity(), 0u);
  EXPECT_EQ(pool.Acquire(1), nullptr);
}

TEST_F(PoolTest, AcquireAndReleaseDoNotTouchTheHeap) {
  Pool<Tracked> pool;
  ASSERT_TRUE(pool.Init(arena_, 8).ok());
  testing::ScopedNoAllocation guard("pool");
  for (int i = 0; i < 1000; ++i) {
    Tracked* t = pool.Acquire(i);
    ASSERT_NE(t, nullptr);
    ASSERT_TRUE(pool.Release(t).ok());
  }
}

}  // namespace
}  // namespace glossy::alloc
