// SPDX-License-Identifier: MIT
// The checkpoint's 64 bytes: a round trip, and every damage refused with what is wrong.
#include "firmware_app/checkpoint.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "temp_path.hpp"

namespace glossy::firmware_app {
namespace {

Checkpoint Sample() {
  Checkpoint c;
  c.config_hash = 0x0123456789abcdefULL;
  c.backend = 1;
  c.pace = 2;
  c.submaps = 17;
  c.samples = 123456789012ULL;
  c.digest = 0xfedcba9876543210ULL;
  c.commands = 18;
  return c;
}

TEST(Checkpoint, RoundTrips) {
  const auto bytes = EncodeCheckpoint(Sample());
  const Result<Checkpoint> c = DecodeCheckpoint(bytes);
  ASSERT_TRUE(c.ok()) << c.status().c_str();
  EXPECT_EQ(c->config_hash, Sample().config_hash);
  EXPECT_EQ(c->backend, 1U);
  EXPECT_EQ(c->pace, 2U);
  EXPECT_EQ(c->submaps, 17U);
  EXPECT_EQ(c->samples, Sample().samples);
  EXPECT_EQ(c->digest, Sample().digest);
  EXPECT_EQ(c->commands, 18U);
}

TEST(Checkpoint, EveryChangedByteIsRefused) {
  const auto good = EncodeCheckpoint(Sample());
  for (std::size_t i = 0; i < good.size(); ++i) {
    auto bad = good;
    bad[i] ^= std::byte{0x5a};
    const Result<Checkpoint> c = DecodeCheckpoint(bad);
    ASSERT_FALSE(c.ok()) << "byte " << i;
    const std::string what = c.status().c_str();
    if (i < 8) {
      EXPECT_NE(what.find("not a glossyd checkpoint"), std::string::npos) << what;
    } else if (i < 12) {
      EXPECT_NE(what.find("checkpoint version"), std::string::npos) << what;
    } else {
      EXPECT_TRUE(what.find("CRC mismatch") != std::string::npos ||
                  what.find("header is malformed") != std::string::npos)
          << "byte " << i << ": " << what;
    }
  }
}

TEST(Checkpoint, ATruncatedOrLongerFileIsRefused) {
  const auto good = EncodeCheckpoint(Sample());
  EXPECT_FALSE(DecodeCheckpoint(std::span<const std::byte>(good).first(63)).ok());
  std::vector<std::byte> longer(good.begin(), good.end());
  longer.push_back(std::byte{0});
  const Result<Checkpoint> c = DecodeCheckpoint(longer);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(std::string(c.status().c_str()).find("65 bytes, a checkpoint has 64"),
            std::string::npos)
      << c.status().c_str();
}

TEST(Checkpoint, ReadNamesTheFile) {
  const std::string path = glossy::testing::TempPath("checkpoint_test.bin").string();
  {
    const auto bytes = EncodeCheckpoint(Sample());
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
  ASSERT_TRUE(ReadCheckpoint(path).ok());
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << "{\"not\": \"a checkpoint\"}";
  }
  const Result<Checkpoint> bad = ReadCheckpoint(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().c_str()).find(path + ": "), std::string::npos)
      << bad.status().c_str();
  const Result<Checkpoint> missing = ReadCheckpoint(path + ".absent");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(std::string(missing.status().c_str()).find(".absent"), std::string::npos);
}

TEST(Checkpoint, DigestSeesEveryBitOfADouble) {
  Digest a, b, c;
  a.Add(1.0);
  b.Add(std::nextafter(1.0, 2.0));
  c.Add(1.0);
  EXPECT_NE(a.Value(), b.Value());
  EXPECT_EQ(a.Value(), c.Value());
  Digest z, nz;
  z.Add(0.0);
  nz.Add(-0.0);
  EXPECT_NE(z.Value(), nz.Value());
}

}  // namespace
}  // namespace glossy::firmware_app
