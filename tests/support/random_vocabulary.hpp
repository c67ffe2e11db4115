// SPDX-License-Identifier: MIT
// A vocabulary of `words` words over random SHOT-sized descriptors, for tests that need one of
// the configured size (which words a submap gets does not matter there).
#pragma once

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "features/describe.hpp"
#include "saliency/vocabulary.hpp"

namespace glossy::testing {

inline saliency::Vocabulary RandomVocabulary(std::size_t words) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  std::vector<float> d(4 * words * features::kShotSize);
  for (float& v : d) v = u(rng);
  Result<saliency::Vocabulary> v = saliency::Vocabulary::Build(d, features::kShotSize, words, 1);
  EXPECT_TRUE(v.ok()) << v.status().c_str();
  return std::move(v).value();
}

}  // namespace glossy::testing
