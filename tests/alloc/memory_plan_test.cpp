// SPDX-License-Identifier: MIT
#include "alloc/memory_plan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>

#include "alloc/allocation_counter.hpp"
#include "alloc/checked_size.hpp"

namespace glossy::alloc {
namespace {

TEST(MemoryPlan, CarvesAlignedDisjointSubArenas) {
  MemoryPlan plan;
  ASSERT_TRUE(plan.Add("a", 100, "test").ok());
  ASSERT_TRUE(plan.Add("b", 64, "test").ok());
  ASSERT_TRUE(plan.Add("c", 1, "test").ok());
  EXPECT_EQ(plan.TotalBytes(), 128u + 64u + 64u);
  ASSERT_TRUE(plan.Reserve(1 << 20, /*prefault=*/true).ok());
  Arena* a = plan.Get("a");
  Arena* b = plan.Get("b");
  Arena* c = plan.Get("c");
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(plan.Get("d"), nullptr);
  EXPECT_EQ(a->capacity(), 100u);
  auto pa = a->Allocate(100, 1);
  auto pb = b->Allocate(64, 1);
  auto pc = c->Allocate(1, 1);
  ASSERT_TRUE(pa.ok() && pb.ok() && pc.ok());
  for (void* p : {pa.value(), pb.value(), pc.value()}) {
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % MemoryPlan::kAlignment, 0u);
  }
  // Writing every byte of each sub-arena must not disturb the others.
  std::memset(pa.value(), 1, 100);
  std::memset(pb.value(), 2, 64);
  std::memset(pc.value(), 3, 1);
  EXPECT_EQ(static_cast<unsigned char*>(pa.value())[99], 1);
  EXPECT_EQ(static_cast<unsigned char*>(pb.value())[0], 2);
  EXPECT_FALSE(a->Allocate(1, 1).ok()) << "sub-arenas are bounded by their planned size";
}

TEST(MemoryPlan, RefusesAPlanOverBudgetNamingTheLargest) {
  MemoryPlan plan;
  ASSERT_TRUE(plan.Add("small", 1000, "x").ok());
  ASSERT_TRUE(plan.Add("huge", 5000000, "x").ok());
  ASSERT_TRUE(plan.Add("medium", 200000, "x").ok());
  ASSERT_TRUE(plan.Add("tiny", 10, "x").ok());
  const Status s = plan.Reserve(100000, false);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kOutOfMemory);
  const std::string m(s.message());
  EXPECT_NE(m.find(std::to_string(plan.TotalBytes()) + " bytes"), std::string::npos) << m;
  EXPECT_NE(m.find("budget_bytes is 100000"), std::string::npos) << m;
  const auto huge = m.find("huge"), medium = m.find("medium"), small = m.find("small");
  ASSERT_NE(huge, std::string::npos) << m;
  ASSERT_NE(medium, std::string::npos) << m;
  ASSERT_NE(small, std::string::npos) << m;
  EXPECT_LT(huge, medium);
  EXPECT_LT(medium, small);
  EXPECT_EQ(m.find("tiny"), std::string::npos) << "only the three largest are named";
  EXPECT_FALSE(plan.reserved());
  EXPECT_EQ(plan.Get("huge"), nullptr);
}

TEST(MemoryPlan, RejectsDuplicatesAndLateAdditions) {
  MemoryPlan plan;
  ASSERT_TRUE(plan.Add("a", 10, "x").ok());
  EXPECT_FALSE(plan.Add("a", 10, "x").ok());
  EXPECT_FALSE(plan.Add("", 10, "x").ok());
  ASSERT_TRUE(plan.Reserve(1000, false).ok());
  EXPECT_FALSE(plan.Add("b", 10, "x").ok()) << "the plan is fixed once reserved";
  EXPECT_FALSE(plan.Reserve(1000, false).ok());
}

TEST(MemoryPlan, ReportShowsUseAndHighWater) {
  MemoryPlan plan;
  ASSERT_TRUE(plan.Add("scratch", 1024, "1 KiB").ok());
  ASSERT_TRUE(plan.Reserve(4096, false).ok());
  Arena* arena = plan.Get("scratch");
  const Arena::Mark mark = arena->GetMark();
  ASSERT_TRUE(arena->Allocate(600, 8).ok());
  ASSERT_TRUE(arena->Rewind(mark).ok());
  ASSERT_TRUE(arena->Allocate(100, 8).ok());
  EXPECT_FALSE(arena->Allocate(2000, 8).ok());
  const auto lines = plan.Report();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].name, "scratch");
  EXPECT_EQ(lines[0].bytes, 1024u);
  EXPECT_EQ(lines[0].used, 100u);
  EXPECT_EQ(lines[0].high_water, 600u);
  EXPECT_EQ(lines[0].failures, 1u);
  const std::string table = plan.FormatTable();
  EXPECT_NE(table.find("scratch"), std::string::npos);
  EXPECT_NE(table.find("1 KiB"), std::string::npos);
  EXPECT_NE(table.find("total"), std::string::npos);
}

TEST(MemoryPlan, HeapBoundsCountAgainstTheBudgetButAreNotCarved) {
  MemoryPlan plan;
  ASSERT_TRUE(plan.Add("scratch", 1000, "x").ok());
  ASSERT_TRUE(plan.AddHeapBound("tree", 5000, "worst case").ok());
  EXPECT_FALSE(plan.AddHeapBound("scratch", 1, "x").ok()) << "one name space for both kinds";
  EXPECT_EQ(plan.TotalBytes(), 1024u);
  EXPECT_EQ(plan.HeapBoundBytes(), 5000u);
  EXPECT_EQ(plan.BudgetedBytes(), 6024u);
  const Status over = plan.Reserve(6000, false);
  ASSERT_FALSE(over.ok());
  EXPECT_NE(std::string(over.message()).find("6024 bytes"), std::string::npos) << over.message();
  EXPECT_NE(std::string(over.message()).find("tree"), std::string::npos) << over.message();
  ASSERT_TRUE(plan.Reserve(6024, false).ok());
  EXPECT_NE(plan.Get("scratch"), nullptr);
  EXPECT_EQ(plan.Get("tree"), nullptr) << "a heap bound is not carved from the region";
  plan.RecordHeapUse("tree", 3000);
  plan.RecordHeapUse("tree", 6000);  // over its bound: counted
  plan.RecordHeapUse("tree", 1000);
  plan.RecordHeapUse("scratch", 999);  // not a heap line: ignored
  const auto lines = plan.Report();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_FALSE(lines[0].heap);
  EXPECT_EQ(lines[0].used, 0u);
  EXPECT_TRUE(lines[1].heap);
  EXPECT_EQ(lines[1].bytes, 5000u);
  EXPECT_EQ(lines[1].used, 1000u);
  EXPECT_EQ(lines[1].high_water, 6000u);
  EXPECT_EQ(lines[1].failures, 1u);
  const std::string table = plan.FormatTable();
  EXPECT_NE(table.find(" heap "), std::string::npos) << table;
  EXPECT_NE(table.find("worst case"), std::string::npos) << table;
}

TEST(MemoryPlan, SealMarksTheHeapSealed) {
  // Sealing is process-wide and permanent, so this runs in a child process.
  EXPECT_EXIT(
      {
        MemoryPlan plan;
        if (!plan.Add("a", 10, "x").ok() || !plan.Reserve(100, false).ok()) std::exit(3);
        plan.Seal();
        if (!plan.sealed() || !HeapSealed()) std::exit(4);
        const std::uint64_t before = PostSealAllocations();
        auto* volatile p = new int(1);
        delete p;
        std::exit(PostSealAllocations() == before + 1 ? 0 : 5);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(FormatBytes, PicksAUnit) {
  EXPECT_EQ(FormatBytes(512), "512 B");
  EXPECT_EQ(FormatBytes(2048), "2.0 KiB");
  EXPECT_EQ(FormatBytes(3 * 1024 * 1024), "3.00 MiB");
}

TEST(CheckedSize, OverflowIsDetectedAndSticky) {
  const CheckedSize big = SIZE_MAX / 2 + 1;
  EXPECT_TRUE((big * 2).overflowed());
  EXPECT_TRUE((big + big).overflowed());
  EXPECT_EQ((CheckedSize(1000) * 1000 + 24).value(), 1000024U);
  EXPECT_TRUE(((big * 2) * 0).overflowed()) << "an overflow stays one";
  EXPECT_TRUE(((big * 2) - big).overflowed());
  EXPECT_EQ((CheckedSize(3) - 5).value(), 0U);
  EXPECT_EQ(CheckedSize(65).RoundUp(64).value(), 128U);
  EXPECT_TRUE(CheckedSize(SIZE_MAX - 3).RoundUp(64).overflowed());
  EXPECT_TRUE(CheckedSize::FromDouble(1.8446744073709552e19).overflowed());
  EXPECT_TRUE(CheckedSize::FromDouble(std::nan("")).overflowed());
  EXPECT_TRUE(CheckedSize::FromDouble(-1.0).overflowed());
  EXPECT_EQ(CheckedSize::FromDouble(1e15).value(), 1000000000000000U);
}

// A plan too large for 64 bits says so, naming the line; a plan that fits in 64 bits but not in
// the budget gives its true size. Neither wraps modulo 2^64.
TEST(MemoryPlan, ReportsTheTrueSizeOrThatItOverflowsNamingTheLine) {
  {
    MemoryPlan plan;
    ASSERT_TRUE(plan.Add("queue.small", 1000, "x").ok());
    ASSERT_TRUE(plan.Add("map.global", kSizeOverflow, "GlobalMap::RequiredBytes").ok());
    EXPECT_EQ(plan.TotalBytes(), kSizeOverflow);
    EXPECT_EQ(plan.BudgetedBytes(), kSizeOverflow);
    const Status s = plan.Reserve(SIZE_MAX, false);  // not even an unlimited budget holds it
    ASSERT_FALSE(s.ok());
    const std::string m(s.message());
    EXPECT_NE(m.find("memory plan overflows 64 bits"), std::string::npos) << m;
    EXPECT_NE(m.find("largest: map.global overflows, queue.small"), std::string::npos) << m;
    EXPECT_NE(plan.FormatTable().find("overflow"), std::string::npos);
  }
  {
    // Two lines that fit, whose sum does not (each rounded to 64 bytes, summed checked).
    MemoryPlan plan;
    ASSERT_TRUE(plan.Add("a", SIZE_MAX / 2, "x").ok());
    ASSERT_TRUE(plan.AddHeapBound("b", SIZE_MAX / 2 + 64, "x").ok());
    EXPECT_NE(plan.TotalBytes(), kSizeOverflow);
    EXPECT_EQ(plan.BudgetedBytes(), kSizeOverflow);
    EXPECT_FALSE(plan.Reserve(64ull << 30, false).ok());
  }
  {
    // 1.5e15 voxels of 20 bytes: 3e16 bytes, far beyond any budget, reported exactly.
    MemoryPlan plan;
    const std::size_t bytes = (CheckedSize(1500000000000000) * 20).value();
    ASSERT_TRUE(plan.Add("map.global", bytes, "x").ok());
    const Status s = plan.Reserve(268435456, false);
    ASSERT_FALSE(s.ok());
    const std::string m(s.message());
    EXPECT_NE(m.find("needs 30000000000000000 bytes (26.65 PiB) but memory.budget_bytes is "
                     "268435456; largest: map.global 26.65 PiB"),
              std::string::npos)
        << m;
  }
}

}  // namespace
}  // namespace glossy::alloc
