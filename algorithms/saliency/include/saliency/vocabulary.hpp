// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "alloc/status.hpp"

namespace glossy::saliency {

/// The bag of 3D words: k centres in descriptor space (SHOT352 by default), built offline by
/// k-means++ with a fixed seed (Section III-A). Word assignment is the nearest centre.
class Vocabulary {
 public:
  Vocabulary() = default;

  /// Clusters `descriptors` (count × dimension, row-major; non-finite rows are refused) into
  /// `words` centres: k-means++ seeding from `seed` (std::mt19937_64, so identical on every
  /// platform), then Lloyd iterations until no assignment changes or `max_iterations`. An empty
  /// cluster is re-seeded with the point farthest from its centre.
  [[nodiscard]] static Result<Vocabulary> Build(std::span<const float> descriptors,
                                                std::size_t dimension, std::size_t words,
                                                std::uint64_t seed, int max_iterations = 100);

  /// The nearest centre (squared Euclidean; ties to the lower index). No allocation.
  [[nodiscard]] std::uint32_t Assign(std::span<const float> descriptor) const;

  [[nodiscard]] std::size_t dimension() const { return dimension_; }
  [[nodiscard]] std::size_t size() const { return words_; }
  [[nodiscard]] std::uint64_t seed() const { return seed_; }
  [[nodiscard]] std::uint64_t training_count() const { return training_count_; }
  [[nodiscard]] std::span<const float> centre(std::size_t w) const {
    return std::span<const float>(centres_).subspan(w * dimension_, dimension_);
  }

  /// Writes the file of docs/vocabulary-format.md.
  [[nodiscard]] Status Save(const std::string& path) const;
  /// Reads it; errors name the file, byte offset and reason (magic, version, sizes, CRC-32,
  /// non-finite centres, truncation).
  [[nodiscard]] static Result<Vocabulary> Load(const std::string& path);

 private:
  std::size_t dimension_ = 0, words_ = 0;
  std::uint64_t seed_ = 0, training_count_ = 0;
  std::vector<float> centres_;
};

}  // namespace glossy::saliency
