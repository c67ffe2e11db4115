// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "alloc/arena.hpp"
#include "alloc/status.hpp"

namespace glossy::saliency {

/// One revisit candidate: a submap and its GloSSy score.
struct Candidate {
  std::uint32_t submap = 0;
  double score = 0;   ///< S_G(t) ∈ [0, 1] (Eq. 2).
  double rarity = 0;  ///< G_s(t) (Eq. 1).
};

/// The global submap saliency of Section III-B. Every submap keeps only its word set W_s; an
/// inverted index (word → submaps) gives n_w. With
///   G_s(t) = Σ_{j∈W_s} log2(N(t)/n_wj(t)) = |W_s|·log2 N(t) − Σ_{j∈W_s} log2 n_wj(t),
/// a new submap changes the second sum only for the submaps that share one of its words, so an
/// insertion costs time proportional to the new submap's postings; G_s is then O(1) to read
/// and S_s = G_s / max_i G_i needs the maximum, one pass over the submaps (the score update).
/// Fixed capacity from an arena; no allocation after Init.
class GlossyIndex {
 public:
  GlossyIndex() = default;
  GlossyIndex(const GlossyIndex&) = delete;
  GlossyIndex& operator=(const GlossyIndex&) = delete;

  /// Arena bytes for `max_submaps` submaps over a dictionary of `num_words`.
  static std::size_t RequiredBytes(std::size_t max_submaps, std::size_t num_words);

  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_submaps, std::size_t num_words);

  /// Adds the next submap with its word set (word ids < num_words; duplicates are ignored) and
  /// returns its index. Errors on a bad word id or when the capacity is reached.
  [[nodiscard]] Result<std::uint32_t> AddSubmap(std::span<const std::uint32_t> words);

  /// N(t): submaps so far.
  [[nodiscard]] std::size_t size() const { return num_submaps_; }
  /// n_w(t): submaps that contain word w.
  [[nodiscard]] std::uint32_t WordCount(std::uint32_t w) const { return word_count_[w]; }
  /// Whether submap s contains word w.
  [[nodiscard]] bool Contains(std::uint32_t s, std::uint32_t w) const;
  /// G_s(t) of Eq. 1.
  [[nodiscard]] double Rarity(std::uint32_t s) const;
  /// G_max = max_i G_i(t) (0 with no submaps).
  [[nodiscard]] double MaxRarity() const;
  /// S_G_s(t) = G_s / G_max of Eq. 2 (0 when every G is 0, e.g. with one submap).
  [[nodiscard]] double Score(std::uint32_t s) const;

  /// Writes the best `out.size()` candidates by score, highest first (ties: older submap
  /// first), leaving out the newest `exclude_recent` submaps (the current one and those just
  /// before it, which cannot give a loop closure). Returns how many were written.
  std::size_t TopCandidates(std::size_t exclude_recent, std::span<Candidate> out) const;

 private:
  std::size_t max_submaps_ = 0, num_words_ = 0, words_per_set_ = 0;
  std::size_t num_submaps_ = 0;
  std::span<std::uint64_t> sets_;        // W_s as bitsets, words_per_set_ each
  std::span<std::uint32_t> set_size_;    // |W_s|
  std::span<double> log_sum_;            // Σ_{j∈W_s} log2 n_j
  std::span<std::uint32_t> word_count_;  // n_w
  std::span<std::uint32_t> postings_;    // word w's submaps at [w · max_submaps, …)
};

}  // namespace glossy::saliency
