// SPDX-License-Identifier: MIT
#include "saliency/glossy.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "no_allocation.hpp"

namespace glossy::saliency {
namespace {

struct Index {
  Index(std::size_t submaps, std::size_t words)
      : memory(GlossyIndex::RequiredBytes(submaps, words)), arena(memory) {
    EXPECT_TRUE(index.Init(arena, submaps, words).ok());
  }
  std::vector<std::byte> memory;
  alloc::Arena arena;
  GlossyIndex index;
};

// Eq. 1 evaluated directly from the word sets.
std::vector<double> BruteForceRarity(const std::vector<std::set<std::uint32_t>>& sets) {
  const double N = static_cast<double>(sets.size());
  std::vector<double> g;
  for (const auto& ws : sets) {
    double sum = 0;
    for (std::uint32_t w : ws) {
      const double n = static_cast<double>(
          std::count_if(sets.begin(), sets.end(), [w](const auto& s) { return s.count(w) != 0; }));
      sum += std::log2(N / n);
    }
    g.push_back(sum);
  }
  return g;
}

TEST(Glossy, HandCheckedThreeSubmaps) {
  // W1 = {0, 1}, W2 = {1, 2}, W3 = {1}.
  Index t(3, 50);
  GlossyIndex& g = t.index;
  ASSERT_TRUE(g.AddSubmap(std::vector<std::uint32_t>{0, 1}).ok());
  EXPECT_DOUBLE_EQ(g.Rarity(0), 0.0);  // N = 1: every word is in every submap
  EXPECT_DOUBLE_EQ(g.Score(0), 0.0);
  ASSERT_TRUE(g.AddSubmap(std::vector<std::uint32_t>{1, 2, 2}).ok());  // duplicate ignored
  // N = 2: n0 = 1, n1 = 2, n2 = 1 → G1 = log2(2) + log2(1) = 1, G2 = 1.
  EXPECT_DOUBLE_EQ(g.Rarity(0), 1.0);
  EXPECT_DOUBLE_EQ(g.Rarity(1), 1.0);
  ASSERT_TRUE(g.AddSubmap(std::vector<std::uint32_t>{1}).ok());
  // N = 3: n0 = 1, n1 = 3, n2 = 1 → G1 = G2 = log2 3, G3 = 0; S = 1, 1, 0.
  EXPECT_NEAR(g.Rarity(0), std::log2(3.0), 1e-15);
  EXPECT_NEAR(g.Rarity(1), std::log2(3.0), 1e-15);
  EXPECT_NEAR(g.Rarity(2), 0.0, 1e-15);
  EXPECT_NEAR(g.Score(0), 1.0, 1e-15);
  EXPECT_NEAR(g.Score(2), 0.0, 1e-15);
  EXPECT_EQ(g.WordCount(1), 3u);
  Candidate c[2];
  ASSERT_EQ(g.TopCandidates(1, c), 2u);  // the newest (2) is excluded
  EXPECT_EQ(c[0].submap, 0u);            // tie: the older first
  EXPECT_EQ(c[1].submap, 1u);
}

TEST(Glossy, EqualsBruteForceAfterEveryInsertionOf500Submaps) {
  constexpr std::size_t kSubmaps = 500, kWords = 50;
  Index t(kSubmaps, kWords);
  std::mt19937 rng(5);
  // Word frequencies differ (some words are common, some rare), as in real dictionaries.
  std::vector<double> p(kWords);
  for (std::size_t w = 0; w < kWords; ++w) p[w] = 0.6 / (1.0 + static_cast<double>(w) * 0.3);
  std::vector<std::set<std::uint32_t>> sets;
  for (std::size_t s = 0; s < kSubmaps; ++s) {
    std::set<std::uint32_t> ws;
    std::vector<std::uint32_t> list;
    for (std::uint32_t w = 0; w < kWords; ++w) {
      if (std::bernoulli_distribution(p[w])(rng)) {
        ws.insert(w);
        list.push_back(w);
      }
    }
    sets.push_back(ws);
    ASSERT_TRUE(t.index.AddSubmap(list).ok());
    const std::vector<double> g = BruteForceRarity(sets);
    const double gmax = *std::max_element(g.begin(), g.end());
    for (std::uint32_t i = 0; i < sets.size(); ++i) {
      ASSERT_NEAR(t.index.Rarity(i), g[i], 1e-9 * (1 + g[i]))
          << "after " << s + 1 << ", submap " << i;
      ASSERT_NEAR(t.index.Score(i), gmax > 0 ? g[i] / gmax : 0.0, 1e-9) << i;
    }
    // Top 3 excluding the two newest equals a sort of the brute-force scores.
    Candidate top[3];
    const std::size_t n = t.index.TopCandidates(2, top);
    std::vector<std::pair<double, std::uint32_t>> order;
    for (std::uint32_t i = 0; i + 2 < sets.size(); ++i) order.emplace_back(-g[i], i);
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    ASSERT_EQ(n, std::min<std::size_t>(3, order.size()));
    for (std::size_t k = 0; k < n; ++k) {
      ASSERT_NEAR(top[k].rarity, -order[k].first, 1e-9);
    }
  }
}

TEST(Glossy, BadWordsCapacityAndNoAllocation) {
  Index t(2, 10);
  EXPECT_EQ(t.index.AddSubmap(std::vector<std::uint32_t>{3, 10}).status().code(),
            ErrorCode::kInvalidArgument);
  const std::uint32_t words[] = {1, 2, 3};
  {
    glossy::testing::ScopedNoAllocation guard("glossy");
    ASSERT_TRUE(t.index.AddSubmap(words).ok());
    ASSERT_TRUE(t.index.AddSubmap(words).ok());
    Candidate c[3];
    EXPECT_EQ(t.index.TopCandidates(0, c), 2u);
  }
  EXPECT_EQ(t.index.AddSubmap(words).status().code(), ErrorCode::kCapacityExceeded);
}

}  // namespace
}  // namespace glossy::saliency
