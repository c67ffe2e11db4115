// SPDX-License-Identifier: MIT
#include "alloc/arena.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::alloc {
namespace {

TEST(Arena, AllocationsAreAlignedAndDisjoint) {
  alignas(64) std::byte region[1024];
  Arena arena(region);
  std::vector<std::pair<std::uintptr_t, std::size_t>> blocks;
  for (std::size_t align : {1u, 2u, 4u, 8u, 16u, 32u, 64u}) {
    for (std::size_t bytes : {1u, 3u, 7u, 24u}) {
      auto r = arena.Allocate(bytes, align);
      ASSERT_TRUE(r.ok()) << r.status().message();
      const auto p = reinterpret_cast<std::uintptr_t>(r.value());
      EXPECT_EQ(p % align, 0u) << "align " << align;
      EXPECT_TRUE(arena.Owns(r.value()));
      blocks.emplace_back(p, bytes);
    }
  }
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    for (std::size_t j = i + 1; j < blocks.size(); ++j) {
      const bool disjoint = blocks[i].first + blocks[i].second <= blocks[j].first ||
                            blocks[j].first + blocks[j].second <= blocks[i].first;
      EXPECT_TRUE(disjoint) << i << " overlaps " << j;
    }
  }
}

TEST(Arena, AlignmentPaddingCountsAsUsed) {
  alignas(64) std::byte region[256];
  Arena arena(region);
  ASSERT_TRUE(arena.Allocate(1, 1).ok());
  ASSERT_TRUE(arena.Allocate(8, 64).ok());
  EXPECT_EQ(arena.used(), 72u);  // 1 byte, 63 padding, 8 bytes
}

TEST(Arena, ExhaustionIsAnErrorValueAndCounted) {
  alignas(16) std::byte region[100];
  Arena arena(region);
  ASSERT_TRUE(arena.Allocate(60, 4).ok());
  auto r = arena.Allocate(41, 4);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kOutOfMemory);
  EXPECT_NE(r.status().message().find("arena exhausted"), std::string_view::npos);
  EXPECT_EQ(arena.failures(), 1u);
  EXPECT_EQ(arena.used(), 60u) << "a refused allocation must not consume space";
  EXPECT_TRUE(arena.Allocate(40, 4).ok()) << "exactly the remaining space is still available";
  EXPECT_FALSE(arena.Allocate(1, 1).ok());
  EXPECT_EQ(arena.Stats().overflows, 2u);
}

TEST(Arena, HugeRequestsDoNotWrapAround) {
  alignas(16) std::byte region[64];
  Arena arena(region);
  ASSERT_TRUE(arena.Allocate(3, 1).ok());
  EXPECT_FALSE(arena.Allocate(SIZE_MAX, 1).ok());
  EXPECT_FALSE(arena.Allocate(SIZE_MAX - 2, 16).ok());
  EXPECT_FALSE(arena.AllocateArray<std::uint64_t>(SIZE_MAX / 4).ok());
  EXPECT_EQ(arena.used(), 3u);
}

TEST(Arena, RejectsBadAlignment) {
  alignas(16) std::byte region[64];
  Arena arena(region);
  EXPECT_EQ(arena.Allocate(8, 0).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(arena.Allocate(8, 24).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(arena.used(), 0u);
}

TEST(Arena, EmptyArenaRefusesEverything) {
  Arena arena;
  EXPECT_FALSE(arena.Allocate(1, 1).ok());
  EXPECT_EQ(arena.capacity(), 0u);
}

TEST(Arena, MarkRewindReusesSpaceAndKeepsHighWater) {
  alignas(16) std::byte region[256];
  Arena arena(region);
  ASSERT_TRUE(arena.Allocate(16, 16).ok());
  const Arena::Mark mark = arena.GetMark();
  auto a = arena.Allocate(100, 4);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(arena.used(), 116u);
  ASSERT_TRUE(arena.Rewind(mark).ok());
  EXPECT_EQ(arena.used(), 16u);
  EXPECT_EQ(arena.high_water(), 116u);
  auto b = arena.Allocate(100, 4);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a.value(), b.value()) << "rewound space is handed out again";
}

TEST(Arena, RewindBeyondPositionIsRefused) {
  alignas(16) std::byte region[64];
  Arena arena(region);
  ASSERT_TRUE(arena.Allocate(32, 1).ok());
  const Arena::Mark late = arena.GetMark();
  arena.Reset();
  EXPECT_FALSE(arena.Rewind(late).ok());
  EXPECT_EQ(arena.used(), 0u);
}

TEST(Arena, AllocateArrayValueInitialises) {
  alignas(16) std::byte region[256];
  for (auto& b : region) b = std::byte{0xAB};
  Arena arena(region);
  auto r = arena.AllocateArray<std::uint32_t>(10);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.value().size(), 10u);
  for (std::uint32_t v : r.value()) EXPECT_EQ(v, 0u);
}

TEST(Arena, AllocatesWithoutTouchingTheHeap) {
  alignas(16) std::byte region[4096];
  Arena arena(region);
  testing::ScopedNoAllocation guard("arena");
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(arena.Allocate(16, 8).ok());
  EXPECT_FALSE(arena.Allocate(100000, 8).ok());  // the error path must not allocate either
}

}  // namespace
}  // namespace glossy::alloc
