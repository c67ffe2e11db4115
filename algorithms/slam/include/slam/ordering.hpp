// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>

#include "alloc/arena.hpp"
#include "alloc/status.hpp"

namespace glossy::slam {

/// Fill-reducing elimination ordering by exact minimum degree on the variable graph, using
/// bitset adjacency in arena memory (n²/8 bytes for n variables). Variables flagged as
/// constrained are eliminated after all others, in index order (iSAM keeps the newest pose
/// last so that its marginal is the last diagonal block of the factor).
class MinimumDegreeOrdering {
 public:
  MinimumDegreeOrdering() = default;
  MinimumDegreeOrdering(const MinimumDegreeOrdering&) = delete;
  MinimumDegreeOrdering& operator=(const MinimumDegreeOrdering&) = delete;

  /// Arena bytes for up to `max_variables`.
  static std::size_t RequiredBytes(std::size_t max_variables);

  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_variables);

  /// Writes the elimination order of n variables to `order` (order[position] = variable).
  /// `edges` are variable pairs sharing a factor; `constrained` (size n, or empty) marks the
  /// variables to eliminate last.
  [[nodiscard]] Status Compute(std::size_t n,
                               std::span<const std::pair<std::uint32_t, std::uint32_t>> edges,
                               std::span<const std::uint8_t> constrained,
                               std::span<std::uint32_t> order);

 private:
  std::size_t max_n_ = 0;
  std::span<std::uint64_t> bits_;
  std::span<std::uint32_t> degree_;
  std::span<std::uint8_t> alive_;
};

}  // namespace glossy::slam
