// SPDX-License-Identifier: MIT
#include "slam/ordering.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace glossy::slam {
namespace {

using Edges = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

// Exact minimum degree on the dense elimination graph (the ordering as it was before the
// quotient graph: lowest index among the minimum degree, constrained variables last).
std::vector<std::uint32_t> DenseMinimumDegree(std::size_t n, const Edges& edges,
                                              const std::vector<std::uint8_t>& constrained) {
  std::vector<std::vector<bool>> adj(n, std::vector<bool>(n, false));
  for (const auto& [u, v] : edges) {
    if (u != v) adj[u][v] = adj[v][u] = true;
  }
  std::vector<bool> alive(n, true);
  std::vector<std::uint32_t> order;
  auto degree = [&](std::size_t v) {
    std::size_t d = 0;
    for (std::size_t u = 0; u < n; ++u) d += alive[u] && adj[v][u] ? 1 : 0;
    return d;
  };
  for (std::size_t step = 0; step < n; ++step) {
    std::size_t best = n;
    for (std::size_t v = 0; v < n; ++v) {
      if (!alive[v] || (!constrained.empty() && constrained[v])) continue;
      if (best == n || degree(v) < degree(best)) best = v;
    }
    if (best == n) {
      for (best = 0; !alive[best]; ++best) {
      }
    }
    alive[best] = false;
    order.push_back(static_cast<std::uint32_t>(best));
    for (std::size_t a = 0; a < n; ++a) {
      if (!alive[a] || !adj[best][a]) continue;
      for (std::size_t b = 0; b < n; ++b) {
        if (b != a && alive[b] && adj[best][b]) adj[a][b] = true;
      }
    }
  }
  return order;
}

// Off-diagonal non-zeros of the Cholesky factor of the pattern under `order` (symbolic
// elimination on sets: the fill).
std::size_t Fill(std::size_t n, const Edges& edges, const std::vector<std::uint32_t>& order) {
  std::vector<std::uint32_t> pos(n);
  for (std::size_t p = 0; p < n; ++p) pos[order[p]] = static_cast<std::uint32_t>(p);
  std::vector<std::vector<std::uint32_t>> below(n);  // rows below the diagonal, per column
  for (const auto& [u, v] : edges) {
    if (u == v) continue;
    const std::uint32_t a = std::min(pos[u], pos[v]), b = std::max(pos[u], pos[v]);
    below[a].push_back(b);
  }
  std::size_t fill = 0;
  for (std::size_t j = 0; j < n; ++j) {
    auto& col = below[j];
    std::sort(col.begin(), col.end());
    col.erase(std::unique(col.begin(), col.end()), col.end());
    fill += col.size();
    if (col.empty()) continue;
    auto& parent = below[col[0]];
    parent.insert(parent.end(), col.begin() + 1, col.end());
  }
  return fill;
}

std::vector<std::uint32_t> Order(std::size_t n, const Edges& edges,
                                 const std::vector<std::uint8_t>& constrained) {
  std::vector<std::byte> memory(MinimumDegreeOrdering::RequiredBytes(n, edges.size()));
  alloc::Arena arena(memory);
  MinimumDegreeOrdering ordering;
  EXPECT_TRUE(ordering.Init(arena, n, edges.size()).ok());
  std::vector<std::uint32_t> order(n);
  const Status s = ordering.Compute(n, edges, constrained, order);
  EXPECT_TRUE(s.ok()) << s.message();
  return order;
}

TEST(MinimumDegreeOrdering, EqualsTheDenseExactMinimumDegree) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 5 + static_cast<std::size_t>(trial) * 2;
    std::uniform_int_distribution<std::uint32_t> pick(0, static_cast<std::uint32_t>(n - 1));
    Edges edges;
    // A pose-graph-like walk with loop closures, duplicates and self-pairs.
    for (std::uint32_t i = 1; i < n; ++i) edges.emplace_back(i - 1, i);
    const int loops = trial % 3 == 0 ? static_cast<int>(n) * 2 : static_cast<int>(n) / 3;
    for (int k = 0; k < loops; ++k) edges.emplace_back(pick(rng), pick(rng));
    std::vector<std::uint8_t> constrained;
    if (trial % 2 == 0) {
      constrained.assign(n, 0);
      constrained[pick(rng)] = 1;
      if (trial % 4 == 0) constrained[pick(rng)] = 1;
    }
    const std::vector<std::uint32_t> expected = DenseMinimumDegree(n, edges, constrained);
    const std::vector<std::uint32_t> got = Order(n, edges, constrained);
    ASSERT_EQ(got, expected) << "trial " << trial << ", n " << n;
  }
}

TEST(MinimumDegreeOrdering, MemoryGrowsWithTheEdgesNotTheSquare) {
  // A 200,000-variable chain: the dense bitset took n²/8 = 5 GB.
  constexpr std::size_t n = 200000;
  Edges edges;
  for (std::uint32_t i = 1; i < n; ++i) edges.emplace_back(i - 1, i);
  EXPECT_LT(MinimumDegreeOrdering::RequiredBytes(n, edges.size()), 64 * n);
  std::vector<std::uint8_t> constrained(n, 0);
  constrained[n - 1] = 1;
  const std::vector<std::uint32_t> order = Order(n, edges, constrained);
  EXPECT_EQ(order.back(), n - 1);
  EXPECT_EQ(Fill(n, edges, order), n - 1) << "a chain eliminated from its ends has no fill";
}

TEST(MinimumDegreeOrdering, GridFillIsThatOfTheDenseOrdering) {
  // A 12 × 12 grid: the quotient graph must give the same order, hence the same fill.
  constexpr std::uint32_t side = 12;
  Edges edges;
  for (std::uint32_t r = 0; r < side; ++r) {
    for (std::uint32_t c = 0; c < side; ++c) {
      if (c + 1 < side) edges.emplace_back(r * side + c, r * side + c + 1);
      if (r + 1 < side) edges.emplace_back(r * side + c, (r + 1) * side + c);
    }
  }
  const std::size_t n = side * side;
  const std::vector<std::uint32_t> got = Order(n, edges, {});
  EXPECT_EQ(got, DenseMinimumDegree(n, edges, {}));
  std::vector<std::uint32_t> natural(n);
  for (std::uint32_t i = 0; i < n; ++i) natural[i] = i;
  EXPECT_LT(Fill(n, edges, got), Fill(n, edges, natural));
}

TEST(MinimumDegreeOrdering, CapacityIsChecked) {
  std::vector<std::byte> memory(MinimumDegreeOrdering::RequiredBytes(4, 2));
  alloc::Arena arena(memory);
  MinimumDegreeOrdering ordering;
  ASSERT_TRUE(ordering.Init(arena, 4, 2).ok());
  const Edges edges = {{0, 1}, {1, 2}, {2, 3}};
  std::vector<std::uint32_t> order(4);
  EXPECT_EQ(ordering.Compute(4, edges, {}, order).code(), ErrorCode::kCapacityExceeded);
  EXPECT_EQ(ordering.Compute(5, {}, {}, order).code(), ErrorCode::kCapacityExceeded);
}

}  // namespace
}  // namespace glossy::slam
