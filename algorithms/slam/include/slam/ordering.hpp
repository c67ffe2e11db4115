// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>

#include "alloc/arena.hpp"
#include "alloc/status.hpp"

namespace glossy::slam {

/// Fill-reducing elimination ordering by exact minimum degree on the quotient graph
/// (George & Liu): eliminated variables become elements that stand for the cliques they
/// created, so storage stays within that of the input graph (8 bytes per edge and 37 per
/// variable), never n². Ties go to the lowest variable
/// index. Variables flagged as constrained are eliminated after all others, in index order
/// (iSAM keeps the newest pose last so that its marginal is the last diagonal block of the
/// factor).
class MinimumDegreeOrdering {
 public:
  MinimumDegreeOrdering() = default;
  MinimumDegreeOrdering(const MinimumDegreeOrdering&) = delete;
  MinimumDegreeOrdering& operator=(const MinimumDegreeOrdering&) = delete;

  /// Arena bytes for up to `max_variables` and `max_edges` variable pairs.
  static std::size_t RequiredBytes(std::size_t max_variables, std::size_t max_edges);

  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_variables, std::size_t max_edges);

  /// Writes the elimination order of n variables to `order` (order[position] = variable).
  /// `edges` are variable pairs sharing a factor (duplicates and self-pairs allowed);
  /// `constrained` (size n, or empty) marks the variables to eliminate last.
  [[nodiscard]] Status Compute(std::size_t n,
                               std::span<const std::pair<std::uint32_t, std::uint32_t>> edges,
                               std::span<const std::uint8_t> constrained,
                               std::span<std::uint32_t> order);

 private:
  // Moves every live list to the front of iw_ (they keep their order); returns the new end.
  std::size_t Compact(std::size_t n, std::size_t end);
  // A fresh mark tag (marks are reset when the counter would wrap).
  std::uint32_t NextTag(std::size_t n);
  // Binary min-heap on (degree, index) of the variables that may be picked.
  bool HeapLess(std::uint32_t a, std::uint32_t b) const;
  void HeapUp(std::size_t at);
  void HeapDown(std::size_t at);

  std::size_t max_n_ = 0;
  std::size_t max_edges_ = 0;
  std::span<std::uint32_t> iw_;      // list storage: variables' and elements' lists
  std::span<std::uint32_t> pe_;      // start of each list in iw_
  std::span<std::uint32_t> len_;     // length of each list
  std::span<std::uint32_t> elen_;    // a variable's list: elements first, elen_ of them
  std::span<std::uint32_t> degree_;  // external degree of each variable
  std::span<std::uint32_t> mark_;    // tags for set operations
  std::span<std::uint32_t> heap_, heap_pos_;
  std::span<std::uint8_t> status_;  // kVariable, kElement or kAbsorbed
  std::size_t heap_size_ = 0;
  std::uint32_t tag_ = 0;
};

}  // namespace glossy::slam
