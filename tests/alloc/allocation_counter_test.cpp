// SPDX-License-Identifier: MIT
#include "alloc/allocation_counter.hpp"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::alloc {
namespace {

// Escapes a pointer so the compiler cannot elide the allocation.
void* volatile g_sink = nullptr;

TEST(AllocationCounter, HookIsLinkedIntoTests) { EXPECT_TRUE(AllocationHookInstalled()); }

TEST(AllocationCounter, CountsThisThreadsAllocationsAndBytes) {
  ScopedAllocationCounter counter;
  auto* p = new std::uint64_t[10];
  g_sink = p;
  delete[] p;
  auto q = std::make_unique<std::array<char, 300>>();
  g_sink = q.get();
  EXPECT_EQ(counter.allocations(), 2u);
  EXPECT_EQ(counter.bytes(), 80u + 300u);
}

TEST(AllocationCounter, CountsAlignedAndNothrowForms) {
  struct alignas(128) Wide {
    char c[256];
  };
  ScopedAllocationCounter counter;
  auto* w = new Wide;
  g_sink = w;
  delete w;
  auto* n = new (std::nothrow) int(3);
  g_sink = n;
  delete n;
  EXPECT_EQ(counter.allocations(), 2u);
}

TEST(AllocationCounter, OtherThreadsAreNotCountedHere) {
  ScopedAllocationCounter counter;
  std::uint64_t in_thread = 0;
  std::thread worker([&] {
    ScopedAllocationCounter c;
    std::vector<int> v(1000);
    g_sink = v.data();
    in_thread = c.allocations();
  });  // creating the thread may allocate on this thread, so compare before it
  worker.join();
  EXPECT_EQ(in_thread, 1u);
  const std::uint64_t after_join = counter.allocations();
  {
    std::vector<int> v(5);
    g_sink = v.data();
  }
  EXPECT_EQ(counter.allocations(), after_join + 1);
}

TEST(AllocationCounter, ProcessCountsAdvance) {
  const AllocationCounts before = ProcessAllocationCounts();
  auto* p = new int(1);
  g_sink = p;
  delete p;
  const AllocationCounts after = ProcessAllocationCounts();
  EXPECT_GE(after.allocations, before.allocations + 1);
  EXPECT_GE(after.deallocations, before.deallocations + 1);
}

TEST(ScopedNoAllocation, CatchesAnAllocation) {
  EXPECT_NONFATAL_FAILURE(
      {
        testing::ScopedNoAllocation guard("catching");
        auto p = std::make_unique<std::string>(100, 'x');
        g_sink = p.get();
      },
      "heap allocation in a no-allocation scope (catching): 2 allocation(s)");
}

TEST(ScopedNoAllocation, PassesWhenNothingIsAllocated) {
  testing::ScopedNoAllocation guard("quiet");
  int x = 0;
  for (int i = 0; i < 100; ++i) x += i;
  EXPECT_EQ(x, 4950);
}

}  // namespace
}  // namespace glossy::alloc
