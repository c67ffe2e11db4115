// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>

namespace glossy::alloc {

/// Heap activity counted by the allocation hook (target glossy_alloc_hook, linked into glossyd,
/// the tools and the tests) at the level of malloc: malloc, calloc, realloc, aligned_alloc,
/// posix_memalign and free, so allocations by Eigen, OctoMap, FCL, Cyclone DDS and the C++
/// library count as well as operator new. Every successful realloc (moving or in place) counts
/// as one allocation and one deallocation.
struct AllocationCounts {
  std::uint64_t allocations = 0;
  std::uint64_t deallocations = 0;
  std::uint64_t bytes_allocated = 0;
};

/// True when the counting hook is linked into this program (and, in sanitizer builds, the
/// sanitizer accepted its malloc/free hooks).
[[nodiscard]] bool AllocationHookInstalled() noexcept;

/// Heap activity of the calling thread since it started.
[[nodiscard]] AllocationCounts ThreadAllocationCounts() noexcept;

/// Heap activity of the whole process since it started.
[[nodiscard]] AllocationCounts ProcessAllocationCounts() noexcept;

/// Marks the end of start-up: from now on every heap allocation is also counted as a
/// post-seal allocation (MemoryPlan::Seal calls this).
void SealHeap() noexcept;

/// True once SealHeap has been called.
[[nodiscard]] bool HeapSealed() noexcept;

/// Heap allocations made anywhere in the process after SealHeap.
[[nodiscard]] std::uint64_t PostSealAllocations() noexcept;

/// Counts the calling thread's heap allocations between its construction and now.
class ScopedAllocationCounter {
 public:
  ScopedAllocationCounter() noexcept : start_(ThreadAllocationCounts()) {}
  ScopedAllocationCounter(const ScopedAllocationCounter&) = delete;
  ScopedAllocationCounter& operator=(const ScopedAllocationCounter&) = delete;

  /// Allocations by this thread since construction.
  [[nodiscard]] std::uint64_t allocations() const noexcept {
    return ThreadAllocationCounts().allocations - start_.allocations;
  }
  /// Bytes allocated by this thread since construction.
  [[nodiscard]] std::uint64_t bytes() const noexcept {
    return ThreadAllocationCounts().bytes_allocated - start_.bytes_allocated;
  }

 private:
  AllocationCounts start_;
};

namespace internal {
// Called by the hook only.
void RecordAllocation(std::size_t bytes) noexcept;
void RecordDeallocation() noexcept;
void MarkHookInstalled() noexcept;
}  // namespace internal

}  // namespace glossy::alloc
