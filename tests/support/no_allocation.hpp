// SPDX-License-Identifier: MIT
#pragma once

#include <gtest/gtest.h>

#include <cstdint>

#include "alloc/allocation_counter.hpp"

#ifdef EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>
#endif

namespace glossy::testing {

/// Fails the running test (non-fatally) if the calling thread allocates from the heap between
/// construction and destruction, counted at malloc level (so Eigen's, OctoMap's and the C
/// library's allocations count). Requires the counting hook (glossy_alloc_hook) to be linked;
/// fails at construction otherwise, so a missing hook cannot pass silently. With
/// EIGEN_RUNTIME_NO_MALLOC (defined for every target) it also forbids Eigen's heap, so that
/// Eigen itself stops at the allocating expression in builds where eigen_assert is on (CI's
/// builds define NDEBUG: there the malloc counter is what catches it). Eigen's flag is one
/// process-wide bool: use one guard at a time when several threads run Eigen code.
class ScopedNoAllocation {
 public:
  explicit ScopedNoAllocation(const char* what = "scope") : what_(what) {
    if (!alloc::AllocationHookInstalled()) {
      ADD_FAILURE() << "ScopedNoAllocation: the allocation-counting hook is not linked";
    }
#ifdef EIGEN_RUNTIME_NO_MALLOC
    eigen_was_allowed_ = Eigen::internal::is_malloc_allowed();
    Eigen::internal::set_is_malloc_allowed(false);
#endif
  }
  ScopedNoAllocation(const ScopedNoAllocation&) = delete;
  ScopedNoAllocation& operator=(const ScopedNoAllocation&) = delete;
  ~ScopedNoAllocation() {
    // Read the counts before building the failure message, which allocates itself.
    const std::uint64_t allocations = counter_.allocations();
    const std::uint64_t bytes = counter_.bytes();
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(eigen_was_allowed_);
#endif
    if (allocations != 0) {
      ADD_FAILURE() << "heap allocation in a no-allocation scope (" << what_ << "): " << allocations
                    << " allocation(s), " << bytes << " bytes";
    }
  }

 private:
  const char* what_;
#ifdef EIGEN_RUNTIME_NO_MALLOC
  bool eigen_was_allowed_ = true;
#endif
  alloc::ScopedAllocationCounter counter_;
};

}  // namespace glossy::testing
