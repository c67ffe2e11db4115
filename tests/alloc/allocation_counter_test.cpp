// SPDX-License-Identifier: MIT
// Eigen's own no-malloc check is an eigen_assert; this file keeps assertions on to show it too
// (no other file of this binary uses Eigen's allocation functions).
#undef NDEBUG
#include "alloc/allocation_counter.hpp"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdlib>
#include <cstring>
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

// The counter works at malloc level: C allocations by libraries (OctoMap, FCL, Cyclone DDS,
// civetweb, the C library itself) are seen as well as operator new.
TEST(AllocationCounter, CountsEveryCAllocationFunction) {
  ScopedAllocationCounter counter;
  void* a = std::malloc(24);
  g_sink = a;
  void* b = std::calloc(4, 8);
  g_sink = b;
  void* c = std::realloc(nullptr, 16);  // a realloc of nothing is a malloc
  g_sink = c;
  void* d = std::aligned_alloc(64, 128);
  g_sink = d;
  void* e = nullptr;
  ASSERT_EQ(posix_memalign(&e, 32, 40), 0);
  g_sink = e;
  char* s = strdup("inside the C library");
  g_sink = s;
  EXPECT_EQ(counter.allocations(), 6u);
  EXPECT_EQ(counter.bytes(), 24u + 32u + 16u + 128u + 40u + 21u);
  const std::uint64_t freed_before = ThreadAllocationCounts().deallocations;
  for (void* p : {a, b, c, d, e, static_cast<void*>(s)}) std::free(p);
  EXPECT_EQ(ThreadAllocationCounts().deallocations - freed_before, 6u);
}

TEST(ScopedNoAllocation, CatchesAMallocAndAnEigenDynamicTemporary) {
  EXPECT_NONFATAL_FAILURE(
      {
        testing::ScopedNoAllocation guard("malloc");
        g_sink = std::malloc(8);
        std::free(g_sink);
      },
      "heap allocation in a no-allocation scope (malloc): 1 allocation(s), 8 bytes");
  // Eigen's dynamic matrices allocate through its aligned_malloc (std::malloc), which operator
  // new never sees: this is the case the malloc-level counter exists for.
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(6, 6);
  EXPECT_NONFATAL_FAILURE(
      {
        testing::ScopedNoAllocation guard("eigen");
        // As in a build without assertions (CI's), where Eigen's own check is compiled out.
        Eigen::internal::set_is_malloc_allowed(true);
        Eigen::MatrixXd product = a * a;  // a dynamic temporary and the result
        g_sink = product.data();
      },
      "heap allocation in a no-allocation scope (eigen)");
}

TEST(ScopedNoAllocationDeathTest, EigenStopsAtTheAllocatingExpressionWhenAssertionsAreOn) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        testing::ScopedNoAllocation guard("eigen");
        Eigen::MatrixXd m(8, 8);
        g_sink = m.data();
      },
      "heap allocation is forbidden");
}

TEST(ScopedNoAllocation, PassesWhenNothingIsAllocated) {
  testing::ScopedNoAllocation guard("quiet");
  int x = 0;
  for (int i = 0; i < 100; ++i) x += i;
  EXPECT_EQ(x, 4950);
}

}  // namespace
}  // namespace glossy::alloc
