// SPDX-License-Identifier: MIT
#include "saliency/glossy.hpp"

#include <algorithm>
#include <cmath>

namespace glossy::saliency {

std::size_t GlossyIndex::RequiredBytes(std::size_t max_submaps, std::size_t num_words) {
  const std::size_t words_per_set = (num_words + 63) / 64;
  return max_submaps * (words_per_set * 8 + 4 + 8) + num_words * 4 + num_words * max_submaps * 4 +
         6 * 64;
}

Status GlossyIndex::Init(alloc::Arena& arena, std::size_t max_submaps, std::size_t num_words) {
  if (max_submaps == 0 || num_words == 0 || max_submaps > UINT32_MAX) {
    return Status::Error(ErrorCode::kInvalidArgument, "glossy: %zu submaps over %zu words",
                         max_submaps, num_words);
  }
  words_per_set_ = (num_words + 63) / 64;
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(sets_, max_submaps * words_per_set_));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(set_size_, max_submaps));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(log_sum_, max_submaps));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(word_count_, num_words));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(postings_, num_words * max_submaps));
  max_submaps_ = max_submaps;
  num_words_ = num_words;
  return Status::Ok();
}

bool GlossyIndex::Contains(std::uint32_t s, std::uint32_t w) const {
  return (sets_[s * words_per_set_ + w / 64] >> (w % 64)) & 1u;
}

Result<std::uint32_t> GlossyIndex::AddSubmap(std::span<const std::uint32_t> words) {
  if (num_submaps_ == max_submaps_) {
    return Status::Error(ErrorCode::kCapacityExceeded, "glossy: submap capacity %zu reached",
                         max_submaps_);
  }
  for (std::uint32_t w : words) {
    if (w >= num_words_) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "glossy: word %u outside the dictionary of %zu", w, num_words_);
    }
  }
  const auto s = static_cast<std::uint32_t>(num_submaps_);
  std::uint64_t* set = &sets_[s * words_per_set_];
  for (std::size_t k = 0; k < words_per_set_; ++k) set[k] = 0;
  set_size_[s] = 0;
  log_sum_[s] = 0;
  for (std::uint32_t w : words) {
    const std::uint64_t bit = 1ull << (w % 64);
    if (set[w / 64] & bit) continue;  // duplicate
    set[w / 64] |= bit;
    ++set_size_[s];
    // n_w grows by one: every submap already holding w sees log2 n_w rise.
    const std::uint32_t n = word_count_[w];
    const double rise =
        n == 0 ? 0.0 : std::log2(static_cast<double>(n + 1)) - std::log2(static_cast<double>(n));
    for (std::uint32_t k = 0; k < n; ++k) log_sum_[postings_[w * max_submaps_ + k]] += rise;
    postings_[w * max_submaps_ + n] = s;
    word_count_[w] = n + 1;
    log_sum_[s] += std::log2(static_cast<double>(n + 1));
  }
  ++num_submaps_;
  return s;
}

double GlossyIndex::Rarity(std::uint32_t s) const {
  return static_cast<double>(set_size_[s]) * std::log2(static_cast<double>(num_submaps_)) -
         log_sum_[s];
}

double GlossyIndex::MaxRarity() const {
  double best = 0;
  for (std::uint32_t s = 0; s < num_submaps_; ++s) best = std::max(best, Rarity(s));
  return best;
}

double GlossyIndex::Score(std::uint32_t s) const {
  const double max = MaxRarity();
  // G_s is a sum of non-negative terms computed as |W_s|·log2 N − Σ log2 n_j: rounding can
  // leave −1e-15 where the true value is 0.
  return max > 0 ? std::clamp(Rarity(s) / max, 0.0, 1.0) : 0.0;
}

std::size_t GlossyIndex::TopCandidates(std::size_t exclude_recent, std::span<Candidate> out) const {
  if (num_submaps_ <= exclude_recent || out.empty()) return 0;
  const double max = MaxRarity();
  const std::size_t eligible = num_submaps_ - exclude_recent;
  std::size_t count = 0;
  for (std::uint32_t s = 0; s < eligible; ++s) {
    const double g = Rarity(s);
    const Candidate c{s, max > 0 ? g / max : 0.0, g};
    // Insert into the sorted prefix (out is small: N = 3 in Table III).
    std::size_t j = count < out.size() ? count++ : out.size();
    if (j == out.size() && !(c.score > out[j - 1].score)) continue;
    if (j == out.size()) --j;
    while (j > 0 && c.score > out[j - 1].score) {
      out[j] = out[j - 1];
      --j;
    }
    out[j] = c;
  }
  return count;
}

}  // namespace glossy::saliency
