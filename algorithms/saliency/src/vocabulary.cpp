// SPDX-License-Identifier: MIT
#include "saliency/vocabulary.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>

#include "alloc/crc32.hpp"
#include "io/file.hpp"

namespace glossy::saliency {
namespace {

constexpr char kMagic[8] = {'G', 'L', 'V', 'O', 'C', 'A', 'B', '\0'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes =
    8 + 4 + 4 + 4 + 8 + 8;  // magic, version, dim, words, seed, count

double SqDist(const float* a, const float* b, std::size_t d) {
  double s = 0;
  for (std::size_t i = 0; i < d; ++i) {
    const double x = static_cast<double>(a[i]) - static_cast<double>(b[i]);
    s += x * x;
  }
  return s;
}

// A uniform double in [0, 1) from 53 random bits (the same on every platform, unlike
// std::uniform_real_distribution).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

template <class T>
void Put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

}  // namespace

Result<Vocabulary> Vocabulary::Build(std::span<const float> descriptors, std::size_t dimension,
                                     std::size_t words, std::uint64_t seed, int max_iterations) {
  if (dimension == 0 || words == 0 || descriptors.size() % dimension != 0) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "vocabulary: %zu values are not rows of dimension %zu", descriptors.size(),
                         dimension);
  }
  const std::size_t n = descriptors.size() / dimension;
  if (n < words) {
    return Status::Error(ErrorCode::kInvalidArgument, "vocabulary: %zu descriptors for %zu words",
                         n, words);
  }
  for (std::size_t i = 0; i < descriptors.size(); ++i) {
    if (!std::isfinite(descriptors[i])) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "vocabulary: descriptor %zu has a non-finite value", i / dimension);
    }
  }
  const float* x = descriptors.data();
  Vocabulary v;
  v.dimension_ = dimension;
  v.words_ = words;
  v.seed_ = seed;
  v.training_count_ = n;
  v.centres_.assign(words * dimension, 0.0f);
  auto centre = [&](std::size_t w) { return v.centres_.data() + w * dimension; };

  // k-means++ seeding: each next centre drawn with probability ∝ D² to the nearest one chosen.
  std::mt19937_64 rng(seed);
  std::vector<double> d2(n, std::numeric_limits<double>::infinity());
  std::size_t first = static_cast<std::size_t>(rng() % n);
  std::memcpy(centre(0), x + first * dimension, dimension * sizeof(float));
  for (std::size_t w = 1; w < words; ++w) {
    double total = 0;
    for (std::size_t i = 0; i < n; ++i) {
      d2[i] = std::min(d2[i], SqDist(x + i * dimension, centre(w - 1), dimension));
      total += d2[i];
    }
    std::size_t pick = n - 1;
    if (total > 0) {
      double target = Uniform(rng) * total;
      for (std::size_t i = 0; i < n; ++i) {
        target -= d2[i];
        if (target < 0) {
          pick = i;
          break;
        }
      }
    } else {
      pick = static_cast<std::size_t>(rng() % n);  // all points coincide with centres
    }
    std::memcpy(centre(w), x + pick * dimension, dimension * sizeof(float));
  }

  // Lloyd iterations.
  std::vector<std::uint32_t> label(n, UINT32_MAX);
  std::vector<double> sum(words * dimension);
  std::vector<std::size_t> count(words);
  for (int iter = 0; iter < max_iterations; ++iter) {
    bool changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t w = v.Assign(descriptors.subspan(i * dimension, dimension));
      changed = changed || w != label[i];
      label[i] = w;
    }
    if (!changed) break;
    std::fill(sum.begin(), sum.end(), 0.0);
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t i = 0; i < n; ++i) {
      ++count[label[i]];
      for (std::size_t k = 0; k < dimension; ++k) {
        sum[label[i] * dimension + k] += static_cast<double>(x[i * dimension + k]);
      }
    }
    for (std::size_t w = 0; w < words; ++w) {
      if (count[w] == 0) {
        // Re-seed an empty cluster with the point farthest from its own centre.
        std::size_t far = 0;
        double best = -1;
        for (std::size_t i = 0; i < n; ++i) {
          const double d = SqDist(x + i * dimension, centre(label[i]), dimension);
          if (d > best) best = d, far = i;
        }
        std::memcpy(centre(w), x + far * dimension, dimension * sizeof(float));
        label[far] = static_cast<std::uint32_t>(w);
        continue;
      }
      for (std::size_t k = 0; k < dimension; ++k) {
        centre(w)[k] = static_cast<float>(sum[w * dimension + k] / static_cast<double>(count[w]));
      }
    }
  }
  return v;
}

namespace {

// Squared distance in four independent double lanes (vectorised by the compiler), giving up as
// soon as a 32-value block shows it cannot beat `bound` (partial distances only grow).
double SqDistBounded(const float* a, const float* b, std::size_t d, double bound) {
  double lane[4] = {0, 0, 0, 0};
  std::size_t i = 0;
  while (i + 32 <= d) {
    for (std::size_t end = i + 32; i < end; i += 4) {
      for (std::size_t k = 0; k < 4; ++k) {
        const double x = static_cast<double>(a[i + k]) - static_cast<double>(b[i + k]);
        lane[k] += x * x;
      }
    }
    if (lane[0] + lane[1] + lane[2] + lane[3] >= bound) return bound;
  }
  double s = lane[0] + lane[1] + lane[2] + lane[3];
  for (; i < d; ++i) {
    const double x = static_cast<double>(a[i]) - static_cast<double>(b[i]);
    s += x * x;
  }
  return s;
}

}  // namespace

std::uint32_t Vocabulary::Assign(std::span<const float> descriptor) const {
  GLOSSY_ASSERT(descriptor.size() == dimension_, "descriptor of %zu values, vocabulary of %zu",
                descriptor.size(), dimension_);
  std::uint32_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t w = 0; w < words_; ++w) {
    const double d =
        SqDistBounded(descriptor.data(), centres_.data() + w * dimension_, dimension_, best_d);
    if (d < best_d) {
      best_d = d;
      best = static_cast<std::uint32_t>(w);
    }
  }
  return best;
}

Status Vocabulary::Save(const std::string& path) const {
  std::string out(kMagic, sizeof kMagic);
  Put(out, kVersion);
  Put(out, static_cast<std::uint32_t>(dimension_));
  Put(out, static_cast<std::uint32_t>(words_));
  Put(out, seed_);
  Put(out, training_count_);
  out.append(reinterpret_cast<const char*>(centres_.data()), centres_.size() * sizeof(float));
  Put(out, Crc32(std::as_bytes(std::span<const char>(out.data(), out.size()))));
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f || !f.write(out.data(), static_cast<std::streamsize>(out.size())) || !f.flush()) {
    return Status::Error(ErrorCode::kIoError, "%s: cannot write", path.c_str());
  }
  return Status::Ok();
}

Result<Vocabulary> Vocabulary::Load(const std::string& path) {
  Result<std::string> file = io::ReadRegularFile(path, io::kMaxVocabularyFileBytes, "vocabulary");
  if (!file.ok()) return file.status();
  const std::string& b = *file;
  auto fail = [&](std::size_t offset, const char* why) {
    return Status::Error(ErrorCode::kDataLoss, "%s: byte %zu: %s", path.c_str(), offset, why);
  };
  if (b.size() < kHeaderBytes + 4) return fail(b.size(), "truncated header");
  if (std::memcmp(b.data(), kMagic, sizeof kMagic) != 0)
    return fail(0, "not a Glossy vocabulary (bad magic)");
  std::uint32_t version, dim, words;
  std::memcpy(&version, b.data() + 8, 4);
  std::memcpy(&dim, b.data() + 12, 4);
  std::memcpy(&words, b.data() + 16, 4);
  if (version != kVersion) return fail(8, "unsupported version");
  if (dim == 0 || words == 0 || dim > 100000 || words > 100000)
    return fail(12, "bad dimension or word count");
  const std::size_t body = kHeaderBytes + static_cast<std::size_t>(dim) * words * sizeof(float);
  if (b.size() != body + 4)
    return fail(b.size() < body + 4 ? b.size() : body + 4,
                b.size() < body + 4 ? "truncated centres" : "trailing bytes");
  std::uint32_t stored;
  std::memcpy(&stored, b.data() + body, 4);
  if (Crc32(std::as_bytes(std::span<const char>(b.data(), body))) != stored) {
    return fail(body, "CRC-32 mismatch (corrupt file)");
  }
  Vocabulary v;
  v.dimension_ = dim;
  v.words_ = words;
  std::memcpy(&v.seed_, b.data() + 20, 8);
  std::memcpy(&v.training_count_, b.data() + 28, 8);
  v.centres_.resize(static_cast<std::size_t>(dim) * words);
  std::memcpy(v.centres_.data(), b.data() + kHeaderBytes, v.centres_.size() * sizeof(float));
  for (std::size_t i = 0; i < v.centres_.size(); ++i) {
    if (!std::isfinite(v.centres_[i])) return fail(kHeaderBytes + i * 4, "non-finite centre value");
  }
  return v;
}

}  // namespace glossy::saliency
