// SPDX-License-Identifier: MIT
#include "slam/ordering.hpp"

#include <bit>

namespace glossy::slam {

std::size_t MinimumDegreeOrdering::RequiredBytes(std::size_t max_variables) {
  const std::size_t words = (max_variables + 63) / 64;
  return max_variables * words * 8 + max_variables * 5 + 3 * 64;
}

Status MinimumDegreeOrdering::Init(alloc::Arena& arena, std::size_t max_variables) {
  const std::size_t words = (max_variables + 63) / 64;
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(bits_, max_variables * words));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(degree_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(alive_, max_variables));
  max_n_ = max_variables;
  return Status::Ok();
}

Status MinimumDegreeOrdering::Compute(
    std::size_t n, std::span<const std::pair<std::uint32_t, std::uint32_t>> edges,
    std::span<const std::uint8_t> constrained, std::span<std::uint32_t> order) {
  if (n > max_n_) {
    return Status::Error(ErrorCode::kCapacityExceeded, "ordering: %zu variables, capacity %zu", n,
                         max_n_);
  }
  GLOSSY_ASSERT(order.size() >= n, "order has %zu slots for %zu variables", order.size(), n);
  const std::size_t words = (n + 63) / 64;
  auto row = [&](std::size_t v) { return bits_.subspan(v * words, words); };
  for (std::size_t i = 0; i < n * words; ++i) bits_[i] = 0;
  for (const auto& [u, v] : edges) {
    GLOSSY_ASSERT(u < n && v < n, "edge (%u, %u) of %zu", u, v, n);
    if (u == v) continue;
    row(u)[v / 64] |= 1ull << (v % 64);
    row(v)[u / 64] |= 1ull << (u % 64);
  }
  for (std::size_t v = 0; v < n; ++v) {
    std::uint32_t d = 0;
    for (std::uint64_t w : row(v)) d += static_cast<std::uint32_t>(std::popcount(w));
    degree_[v] = d;
    alive_[v] = 1;
  }
  const bool has_constraints = !constrained.empty();
  std::size_t next_constrained = 0;
  for (std::size_t step = 0; step < n; ++step) {
    std::size_t best = n;
    for (std::size_t v = 0; v < n; ++v) {
      if (!alive_[v] || (has_constraints && constrained[v])) continue;
      if (best == n || degree_[v] < degree_[best]) best = v;
    }
    if (best == n) {  // only constrained variables remain: take them in index order
      while (!alive_[next_constrained]) ++next_constrained;
      best = next_constrained;
    }
    order[step] = static_cast<std::uint32_t>(best);
    alive_[best] = 0;
    const auto adj_v = row(best);
    for (std::size_t w = 0; w < words; ++w) {
      for (std::uint64_t bitsw = adj_v[w]; bitsw != 0; bitsw &= bitsw - 1) {
        const std::size_t u = w * 64 + static_cast<std::size_t>(std::countr_zero(bitsw));
        const auto adj_u = row(u);
        std::uint32_t d = 0;
        for (std::size_t x = 0; x < words; ++x) {
          adj_u[x] |= adj_v[x];
          if (x == u / 64) adj_u[x] &= ~(1ull << (u % 64));
          if (x == best / 64) adj_u[x] &= ~(1ull << (best % 64));
          d += static_cast<std::uint32_t>(std::popcount(adj_u[x]));
        }
        degree_[u] = d;
      }
    }
  }
  return Status::Ok();
}

}  // namespace glossy::slam
