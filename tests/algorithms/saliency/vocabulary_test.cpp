// SPDX-License-Identifier: MIT
#include "saliency/vocabulary.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "no_allocation.hpp"
#include "temp_path.hpp"

namespace glossy::saliency {
namespace {

std::string TempPath(const std::string& name) {
  return glossy::testing::TempPath("vocab_" + name).string();
}

// n points in `clusters` tight blobs of dimension d.
std::vector<float> Blobs(std::size_t clusters, std::size_t per, std::size_t d, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0, 0.01f);
  std::vector<float> x;
  for (std::size_t c = 0; c < clusters; ++c) {
    for (std::size_t i = 0; i < per; ++i) {
      for (std::size_t k = 0; k < d; ++k)
        x.push_back(static_cast<float>((c * 7 + k * 3) % 11) + noise(rng));
    }
  }
  return x;
}

TEST(Vocabulary, DeterministicForASeedAndRecoversSeparatedClusters) {
  const std::size_t d = 8, k = 5;
  const std::vector<float> x = Blobs(k, 40, d, 1);
  const Result<Vocabulary> a = Vocabulary::Build(x, d, k, 42);
  const Result<Vocabulary> b = Vocabulary::Build(x, d, k, 42);
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().message();
  for (std::size_t w = 0; w < k; ++w) {
    for (std::size_t i = 0; i < d; ++i) EXPECT_EQ(a->centre(w)[i], b->centre(w)[i]);
  }
  // Every blob maps to one word and different blobs to different words.
  std::vector<std::uint32_t> word_of_blob;
  for (std::size_t c = 0; c < k; ++c) {
    const std::uint32_t w = a->Assign(std::span<const float>(x).subspan(c * 40 * d, d));
    for (std::size_t i = 0; i < 40; ++i) {
      EXPECT_EQ(a->Assign(std::span<const float>(x).subspan((c * 40 + i) * d, d)), w);
    }
    word_of_blob.push_back(w);
  }
  std::sort(word_of_blob.begin(), word_of_blob.end());
  EXPECT_EQ(std::unique(word_of_blob.begin(), word_of_blob.end()), word_of_blob.end());
}

TEST(Vocabulary, AssignmentIsTheNearestCentre) {
  const std::size_t d = 16, k = 12;
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> x(600 * d);
  for (float& v : x) v = u(rng);
  const Result<Vocabulary> voc = Vocabulary::Build(x, d, k, 7);
  ASSERT_TRUE(voc.ok());
  std::vector<float> q(d);
  for (int trial = 0; trial < 200; ++trial) {
    for (float& v : q) v = u(rng);
    std::uint32_t best = 0;
    double best_d = 1e300;
    for (std::uint32_t w = 0; w < k; ++w) {
      double s = 0;
      for (std::size_t i = 0; i < d; ++i)
        s += std::pow(static_cast<double>(q[i]) - static_cast<double>(voc->centre(w)[i]), 2);
      if (s < best_d) best_d = s, best = w;
    }
    glossy::testing::ScopedNoAllocation guard("assign");
    EXPECT_EQ(voc->Assign(q), best);
  }
}

TEST(Vocabulary, FileRoundTripAndCorruptionIsDetected) {
  const std::vector<float> x = Blobs(4, 10, 6, 3);
  const Result<Vocabulary> voc = Vocabulary::Build(x, 6, 4, 9);
  ASSERT_TRUE(voc.ok());
  const std::string path = TempPath("v.bin");
  ASSERT_TRUE(voc->Save(path).ok());
  const Result<Vocabulary> back = Vocabulary::Load(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->size(), 4u);
  EXPECT_EQ(back->seed(), 9u);
  EXPECT_EQ(back->training_count(), 40u);
  EXPECT_EQ(back->centre(3)[5], voc->centre(3)[5]);

  std::string bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  auto load_modified = [&](std::string b) {
    const std::string p = TempPath("bad.bin");
    std::ofstream(p, std::ios::binary) << b;
    const Result<Vocabulary> r = Vocabulary::Load(p);
    EXPECT_FALSE(r.ok());
    return r.ok() ? std::string() : std::string(r.status().message());
  };
  std::string flipped = bytes;
  flipped[50] ^= 0x10;
  EXPECT_NE(load_modified(flipped).find("CRC-32 mismatch"), std::string::npos);
  EXPECT_NE(load_modified(bytes.substr(0, bytes.size() - 9)).find("truncated centres"),
            std::string::npos);
  EXPECT_NE(load_modified("GLVOCAX" + bytes.substr(7)).find("byte 0: not a Glossy vocabulary"),
            std::string::npos);
  EXPECT_NE(load_modified(bytes.substr(0, 10)).find("truncated header"), std::string::npos);
  // Issue 17: a directory or device is refused by name, never read (a directory aborted with
  // std::ios_base::failure in `glossy vocab info`, /dev/zero was read until memory ran out).
  const Result<Vocabulary> dir = Vocabulary::Load(glossy::testing::TestTempDir().string());
  ASSERT_FALSE(dir.ok());
  EXPECT_NE(dir.status().message().find("is a directory, not a vocabulary file"),
            std::string_view::npos)
      << dir.status().c_str();
  const Result<Vocabulary> dev = Vocabulary::Load("/dev/zero");
  ASSERT_FALSE(dev.ok());
  EXPECT_NE(dev.status().message().find("is a character device"), std::string_view::npos);
}

TEST(Vocabulary, BadTrainingInput) {
  std::vector<float> x(20, 1.0f);
  EXPECT_FALSE(Vocabulary::Build(x, 3, 2, 1).ok()) << "20 values are not rows of 3";
  EXPECT_FALSE(Vocabulary::Build(x, 4, 6, 1).ok()) << "5 descriptors for 6 words";
  x[7] = std::nanf("");
  EXPECT_FALSE(Vocabulary::Build(x, 4, 2, 1).ok()) << "NaN";
}

}  // namespace
}  // namespace glossy::saliency
