// SPDX-License-Identifier: MIT
#include "alloc/allocation_counter.hpp"

#include <atomic>

namespace glossy::alloc {
namespace {

// Trivial thread_local and atomic objects need no dynamic initialisation, so they are safe to
// touch from operator new at any time, including during static initialisation.
constinit thread_local AllocationCounts t_counts{};
constinit std::atomic<std::uint64_t> g_allocations{0};
constinit std::atomic<std::uint64_t> g_deallocations{0};
constinit std::atomic<std::uint64_t> g_bytes{0};
constinit std::atomic<std::uint64_t> g_post_seal{0};
constinit std::atomic<bool> g_sealed{false};
constinit std::atomic<bool> g_hook{false};

}  // namespace

bool AllocationHookInstalled() noexcept { return g_hook.load(std::memory_order_relaxed); }

AllocationCounts ThreadAllocationCounts() noexcept { return t_counts; }

AllocationCounts ProcessAllocationCounts() noexcept {
  return {g_allocations.load(std::memory_order_relaxed),
          g_deallocations.load(std::memory_order_relaxed), g_bytes.load(std::memory_order_relaxed)};
}

void SealHeap() noexcept { g_sealed.store(true, std::memory_order_release); }

bool HeapSealed() noexcept { return g_sealed.load(std::memory_order_acquire); }

std::uint64_t PostSealAllocations() noexcept { return g_post_seal.load(std::memory_order_relaxed); }

namespace internal {

void RecordAllocation(std::size_t bytes) noexcept {
  ++t_counts.allocations;
  t_counts.bytes_allocated += bytes;
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(bytes, std::memory_order_relaxed);
  if (g_sealed.load(std::memory_order_relaxed)) g_post_seal.fetch_add(1, std::memory_order_relaxed);
}

void RecordDeallocation() noexcept {
  ++t_counts.deallocations;
  g_deallocations.fetch_add(1, std::memory_order_relaxed);
}

void MarkHookInstalled() noexcept { g_hook.store(true, std::memory_order_relaxed); }

}  // namespace internal
}  // namespace glossy::alloc
