// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include "alloc/arena.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"

namespace glossy::alloc {

/// One line of the memory plan's report.
struct MemoryPlanLine {
  std::string name;       ///< Sub-arena name, "queue.sonar".
  std::string basis;      ///< How its size follows from the configuration.
  std::size_t bytes = 0;  ///< Capacity.
  std::size_t used = 0;
  std::size_t high_water = 0;
  std::uint64_t failures = 0;  ///< Allocations the sub-arena refused (heap: uses over the bound).
  bool heap = false;           ///< A heap bound (AddHeapBound), not a sub-arena.
};

/// The process's whole working memory: named sub-arenas whose sizes derive from the
/// configuration's capacities, carved from one region reserved at start. It refuses to start
/// when the plan exceeds the budget. Protocol: Add… → Reserve → Get (init components) → Seal.
class MemoryPlan {
 public:
  /// Every sub-arena starts on this boundary (a cache line).
  static constexpr std::size_t kAlignment = 64;

  MemoryPlan() = default;
  MemoryPlan(const MemoryPlan&) = delete;
  MemoryPlan& operator=(const MemoryPlan&) = delete;
  ~MemoryPlan();

  /// Plans a sub-arena of `bytes` named `name` (unique); `basis` explains its size. Any size is
  /// accepted, alloc::kSizeOverflow (a size computed with CheckedSize that did not fit) too:
  /// Reserve refuses a plan the budget cannot hold.
  [[nodiscard]] Status Add(std::string_view name, std::size_t bytes, std::string_view basis);

  /// Budgets heap that a library allocates itself (OctoMap's trees, say) whose worst case the
  /// configuration bounds: counted against the budget and reported with its use, but not carved
  /// from the region (Get returns nullptr for it). Its owner reports use with RecordHeapUse.
  [[nodiscard]] Status AddHeapBound(std::string_view name, std::size_t bytes,
                                    std::string_view basis);

  /// The owner of heap bound `name` reports that it holds `bytes` now (use and high-water;
  /// a use over the bound is counted in the line's failures). Unknown names are ignored.
  void RecordHeapUse(std::string_view name, std::size_t bytes) noexcept;

  /// Bytes of the region: sub-arenas rounded up to kAlignment. Sums are checked: a line of
  /// alloc::kSizeOverflow bytes (a size that does not fit in 64 bits, see checked_size.hpp) or a
  /// sum that does not fit makes the total kSizeOverflow, never a value wrapped modulo 2^64.
  [[nodiscard]] std::size_t TotalBytes() const noexcept;
  /// Sum of the heap bounds (checked as TotalBytes).
  [[nodiscard]] std::size_t HeapBoundBytes() const noexcept;
  /// What the budget must hold: TotalBytes() + HeapBoundBytes() (checked as TotalBytes).
  [[nodiscard]] std::size_t BudgetedBytes() const noexcept;

  /// Reserves the region and carves the sub-arenas. Fails, reserving nothing, when the plan
  /// (BudgetedBytes) exceeds `budget_bytes` (the message gives the plan's true size, or that it
  /// overflows 64 bits, the budget, and its three largest lines) or the operating system refuses
  /// the memory. `prefault` touches every page now so that no page fault happens later.
  [[nodiscard]] Status Reserve(std::size_t budget_bytes, bool prefault);

  /// The sub-arena named `name`, or nullptr when there is none or the plan is not reserved.
  [[nodiscard]] Arena* Get(std::string_view name) noexcept;

  /// Ends start-up: no more sub-arenas, and heap allocations from now on are counted as
  /// post-seal allocations (see allocation_counter.hpp).
  void Seal() noexcept;

  [[nodiscard]] bool reserved() const noexcept { return region_ != nullptr; }
  [[nodiscard]] bool sealed() const noexcept { return sealed_; }

  /// One line per sub-arena, in the order added.
  [[nodiscard]] std::vector<MemoryPlanLine> Report() const;
  /// Lines planned (sub-arenas and heap bounds).
  [[nodiscard]] std::size_t LineCount() const noexcept { return entries_.size(); }
  /// Line `i` (< LineCount()) as Report gives it, without allocating: its name (valid while the
  /// plan lives), whether it is a heap bound, and its bytes (capacity, used, high-water, refused).
  void Line(std::size_t i, std::string_view& name, bool& heap, ResourceStats& stats) const noexcept;

  /// The report as an aligned text table with a total line.
  [[nodiscard]] std::string FormatTable() const;

 private:
  struct Entry {
    std::string name;
    std::string basis;
    std::size_t bytes = 0;
    Arena arena;
    bool heap = false;
    std::size_t heap_used = 0;
    std::size_t heap_high_water = 0;
    std::uint64_t heap_over = 0;
  };
  Status AddEntry(std::string_view name, std::size_t bytes, std::string_view basis, bool heap);

  std::deque<Entry> entries_;
  std::byte* region_ = nullptr;
  std::size_t region_bytes_ = 0;
  bool sealed_ = false;
};

/// Formats `bytes` for people: "512 B", "3.2 KiB", "21.97 MiB", up to "5.17 EiB".
[[nodiscard]] std::string FormatBytes(std::size_t bytes);

}  // namespace glossy::alloc
