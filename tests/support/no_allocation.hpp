// SPDX-License-Identifier: MIT
#pragma once

#include <gtest/gtest.h>

#include <cstdint>

#include "alloc/allocation_counter.hpp"

namespace glossy::testing {

/// Fails the running test (non-fatally) if the calling thread allocates from the heap between
/// construction and destruction. Requires the counting hook (glossy_alloc_hook) to be linked;
/// fails at construction otherwise, so a missing hook cannot pass silently.
class ScopedNoAllocation {
 public:
  explicit ScopedNoAllocation(const char* what = "scope") : what_(what) {
    if (!alloc::AllocationHookInstalled()) {
      ADD_FAILURE() << "ScopedNoAllocation: the allocation-counting hook is not linked";
    }
  }
  ScopedNoAllocation(const ScopedNoAllocation&) = delete;
  ScopedNoAllocation& operator=(const ScopedNoAllocation&) = delete;
  ~ScopedNoAllocation() {
    // Read the counts before building the failure message, which allocates itself.
    const std::uint64_t allocations = counter_.allocations();
    const std::uint64_t bytes = counter_.bytes();
    if (allocations != 0) {
      ADD_FAILURE() << "heap allocation in a no-allocation scope (" << what_ << "): "
                    << allocations << " allocation(s), " << bytes << " bytes";
    }
  }

 private:
  const char* what_;
  alloc::ScopedAllocationCounter counter_;
};

}  // namespace glossy::testing
