// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "alloc/allocation_counter.hpp"
#include "features/cloud_bundle.hpp"
#include "features/harris.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"
#include "features/point_cloud_io.hpp"
#include "no_allocation.hpp"
#include "shared_data.hpp"
#include "temp_path.hpp"

namespace glossy::features {
namespace {

using glossy::testing::TempPath;

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = TempPath("pcd_test_" + name);
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

// Arena-backed kd-tree and scratch for a test.
struct Tree {
  explicit Tree(std::size_t max_points)
      // The tree's own contract on storage of its own, sized as the bundle that holds one.
      : memory(CloudBundle::RequiredBytes(max_points, 64)), arena(memory) {
    EXPECT_TRUE(tree.Init(arena, max_points).ok());
    EXPECT_TRUE(scratch.Init(arena, max_points).ok());
    EXPECT_TRUE(dists.Init(arena, 64).ok());
  }
  std::vector<std::byte> memory;
  alloc::Arena arena;
  KdTree tree;
  alloc::FixedVector<std::uint32_t> scratch;
  alloc::FixedVector<float> dists;
};

TEST(KdTree, RadiusAndNearestEqualBruteForce) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector3f> pts(3000);
  for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), 0.2f * u(rng));
  for (int i = 0; i < 50; ++i) pts.push_back(pts[static_cast<std::size_t>(i)]);  // duplicates
  Tree t(pts.size());
  ASSERT_TRUE(t.tree.Build(pts).ok());
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector3f q(u(rng), u(rng), 0.2f * u(rng));
    const float r = 0.05f + 0.2f * static_cast<float>(trial % 5);
    t.scratch.Clear();
    const std::size_t found = t.tree.RadiusSearch(q, r, t.scratch);
    std::vector<std::uint32_t> expected;
    for (std::uint32_t i = 0; i < pts.size(); ++i) {
      if ((pts[i] - q).squaredNorm() <= r * r) expected.push_back(i);
    }
    std::vector<std::uint32_t> got(t.scratch.begin(), t.scratch.end());
    std::sort(got.begin(), got.end());
    EXPECT_EQ(found, expected.size());
    EXPECT_EQ(got, expected);
    alloc::InlineVector<std::uint32_t, 10> idx;
    t.tree.Nearest(q, 10, idx, t.dists);
    std::vector<std::pair<float, std::uint32_t>> all;
    for (std::uint32_t i = 0; i < pts.size(); ++i) all.emplace_back((pts[i] - q).squaredNorm(), i);
    std::sort(all.begin(), all.end());
    ASSERT_EQ(idx.size(), 10u);
    for (std::size_t k = 0; k < 10; ++k) EXPECT_FLOAT_EQ(t.dists[k], all[k].first) << k;
  }
}

// Nearest1 with a bound: the same point as Nearest(q, 1) (index and distance, duplicates
// included) whenever that one is within the bound, and false otherwise; queries inside and far
// outside the cloud, bounds from below to above the nearest distance, and exactly at it.
TEST(KdTree, BoundedNearest1IsNearestWithinTheBound) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector3f> pts(2000);
  for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), 0.2f * u(rng));
  for (int i = 0; i < 40; ++i) pts.push_back(pts[static_cast<std::size_t>(i)]);  // duplicates
  Tree t(pts.size());
  ASSERT_TRUE(t.tree.Build(pts).ok());
  int within = 0, beyond = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const float spread = trial % 3 == 0 ? 4.0f : 1.0f;  // a third of the queries far outside
    const Eigen::Vector3f q =
        trial % 7 == 0 ? pts[static_cast<std::size_t>(trial)]
                       : Eigen::Vector3f(spread * u(rng), spread * u(rng), spread * u(rng));
    alloc::InlineVector<std::uint32_t, 1> idx;
    alloc::InlineVector<float, 1> d;
    t.tree.Nearest(q, 1, idx, d);
    ASSERT_EQ(idx.size(), 1u);
    float brute = std::numeric_limits<float>::infinity();
    for (const Eigen::Vector3f& p : pts) brute = std::min(brute, (p - q).squaredNorm());
    EXPECT_FLOAT_EQ(d[0], brute);
    std::uint32_t j = 0;
    float d2 = 0;
    ASSERT_TRUE(t.tree.Nearest1(q, &j, &d2));  // unbounded: Nearest's
    EXPECT_EQ(j, idx[0]);
    EXPECT_EQ(d2, d[0]);
    // k = 5 with a bound: the unbounded five cut at the bound, in the same order.
    alloc::InlineVector<std::uint32_t, 5> idx5, idx5b;
    alloc::InlineVector<float, 5> d5, d5b;
    t.tree.Nearest(q, 5, idx5, d5);
    const float bound5 = d5[2];
    t.tree.Nearest(q, 5, idx5b, d5b, bound5);
    std::size_t expect5 = 0;
    while (expect5 < 5 && d5[expect5] <= bound5) ++expect5;
    ASSERT_EQ(idx5b.size(), expect5);
    for (std::size_t k = 0; k < expect5; ++k) {
      EXPECT_EQ(idx5b[k], idx5[k]);
      EXPECT_EQ(d5b[k], d5[k]);
    }
    for (const float bound : {0.25f * d[0], 0.9f * d[0], d[0], 1.1f * d[0] + 1e-6f, 0.09f}) {
      std::uint32_t jb = 0;
      float d2b = 0;
      const bool ok = t.tree.Nearest1(q, &jb, &d2b, bound);
      EXPECT_EQ(ok, d[0] <= bound) << trial << " bound " << bound << " nearest " << d[0];
      if (ok) {
        ++within;
        EXPECT_EQ(jb, idx[0]);
        EXPECT_EQ(d2b, d[0]);
      } else {
        ++beyond;
      }
    }
  }
  EXPECT_GT(within, 300);
  EXPECT_GT(beyond, 300);
  std::uint32_t j = 0;
  float d2 = 0;
  EXPECT_FALSE(t.tree.Nearest1(pts[0], &j, &d2, -1.0f));  // a negative bound: none
  EXPECT_FALSE(t.tree.Nearest1(pts[0], &j, &d2, std::numeric_limits<float>::quiet_NaN()));
}

TEST(KdTree, BuildAndSearchDoNotAllocateAndCapacityIsChecked) {
  std::vector<Eigen::Vector3f> pts(500);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts[i] = Eigen::Vector3f(static_cast<float>(i % 10), static_cast<float>(i / 10 % 10),
                             static_cast<float>(i / 100));
  }
  Tree t(500);
  {
    glossy::testing::ScopedNoAllocation guard("kd-tree");
    ASSERT_TRUE(t.tree.Build(pts).ok());
    t.tree.RadiusSearch(pts[7], 1.5f, t.scratch);
  }
  pts.resize(501);
  EXPECT_EQ(t.tree.Build(pts).code(), ErrorCode::kCapacityExceeded);
}

TEST(Normals, PlaneAndViewpointOrientation) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j)
      pts.emplace_back(0.01f * static_cast<float>(i), 0.01f * static_cast<float>(j), 1.0f);
  }
  Tree t(pts.size());
  ASSERT_TRUE(t.tree.Build(pts).ok());
  std::vector<Normal> normals(pts.size());
  EstimateNormals(t.tree, 0.025f, Eigen::Vector3f::Zero(), t.scratch, normals);
  for (const Normal& n : normals) {
    ASSERT_TRUE(n.valid);
    EXPECT_NEAR(n.n.z(), -1.0f, 1e-5f) << "faces the viewpoint below the plane";
    EXPECT_NEAR(n.curvature, 0.0f, 1e-6f);
  }
  // Too few neighbours: invalid, as PCL's NaN.
  EstimateNormals(t.tree, 0.001f, Eigen::Vector3f::Zero(), t.scratch, normals);
  EXPECT_FALSE(normals[0].valid);
}

TEST(PointCloudIo, AsciiBinaryAndCompressedReadTheSamePoints) {
  const std::string header =
      "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
      "WIDTH 3\nHEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS 3\n";
  const float v[3][4] = {{1, 2, 3, 9}, {4, 5, 6, 9}, {-7, 8.5f, 0.25f, 9}};
  std::string ascii = header + "DATA ascii\n";
  for (const auto& p : v)
    ascii +=
        std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + " 9\n";
  std::string binary = header + "DATA binary\n";
  binary.append(reinterpret_cast<const char*>(v), sizeof v);
  // binary_compressed: field-major data stored as LZF literal runs (a valid LZF stream).
  std::string plain;
  for (int f = 0; f < 4; ++f) {
    for (const auto& p : v) plain.append(reinterpret_cast<const char*>(&p[f]), 4);
  }
  std::string lzf;
  for (std::size_t i = 0; i < plain.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, plain.size() - i);
    lzf.push_back(static_cast<char>(n - 1));
    lzf.append(plain, i, n);
  }
  std::string compressed = header + "DATA binary_compressed\n";
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(lzf.size()),
                                  static_cast<std::uint32_t>(plain.size())};
  compressed.append(reinterpret_cast<const char*>(sizes), 8);
  compressed += lzf;
  for (const std::string& text : {ascii, binary, compressed}) {
    const Result<PointCloud> c = ReadPcd(WriteTemp("rt.pcd", text));
    ASSERT_TRUE(c.ok()) << c.status().message();
    ASSERT_EQ(c->points.size(), 3u);
    EXPECT_EQ(c->points[2], Eigen::Vector3f(-7, 8.5f, 0.25f));
    EXPECT_EQ(c->viewpoint, Eigen::Vector3f(1, 2, 3));
  }
}

// binary_compressed with a back-reference (the literal-run test above never copies from the
// output): 3 points of x = y = z = 1.0f are 36 bytes of one 4-byte pattern, an 8-byte stream: a
// 4-byte literal run, then a long back-reference of 32 bytes at distance 4 (overlapping).
TEST(PointCloudIo, CompressedBackReferencesDecode) {
  const std::string header =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\n"
      "DATA binary_compressed\n";
  const float one = 1.0f;
  std::string lzf(1, '\x03');
  lzf.append(reinterpret_cast<const char*>(&one), 4);
  lzf += std::string{'\xE0', static_cast<char>(32 - 2 - 7), '\x03'};
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(lzf.size()), 36};
  std::string text = header;
  text.append(reinterpret_cast<const char*>(sizes), 8);
  text += lzf;
  const Result<PointCloud> c = ReadPcd(WriteTemp("backref.pcd", text));
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->points.size(), 3u);
  for (const auto& p : c->points) EXPECT_EQ(p, Eigen::Vector3f(1, 1, 1));
  // One byte short of the declared size: refused before decoding into memory.
  std::string shorter = header;
  const std::uint32_t wrong[2] = {sizes[0], 37};
  shorter.append(reinterpret_cast<const char*>(wrong), 8);
  shorter += lzf;
  EXPECT_FALSE(ReadPcd(WriteTemp("backref_bad.pcd", shorter)).ok());
}

TEST(PointCloudIo, BadFilesGiveErrorsNamingWhere) {
  const std::string h =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n";
  auto error = [](const std::string& text) {
    const Result<PointCloud> c = ReadPcd(WriteTemp("bad.pcd", text));
    EXPECT_FALSE(c.ok());
    return c.ok() ? std::string() : std::string(c.status().message());
  };
  EXPECT_NE(
      error(h + "DATA ascii\n1 2 3\n").find("truncated: 2 points cannot fit in the 6 data bytes"),
      std::string::npos);
  EXPECT_NE(error(h + "DATA ascii\n1 2 3          \n").find("truncated: 1 of 2 points"),
            std::string::npos);
  EXPECT_NE(error(h + "DATA ascii\n1 2 3\n4 5      \n").find(":10: expected 3 values, found 2"),
            std::string::npos);
  EXPECT_NE(error(h + "DATA ascii\n1 2 3\nnan 5 6\n").find("point 1: is not finite"),
            std::string::npos);
  EXPECT_NE(
      error(h + "DATA binary\n12345678").find("truncated: 2 points cannot fit in the 8 data bytes"),
      std::string::npos);
  EXPECT_NE(
      error("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 4026531840\n").find(":4: bad COUNT"),
      std::string::npos);
  EXPECT_NE(error("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4294967296\nHEIGHT "
                  "4294967296\nDATA ascii\n")
                .find("WIDTH x HEIGHT overflows"),
            std::string::npos);
  EXPECT_NE(error(h + "DATA binary").find("cannot fit in the 0 data bytes"), std::string::npos)
      << "no newline after DATA";
  EXPECT_NE(error("FIELDS x y z\nSIZE 4 4\n").find(":2: SIZE has 2 entries for 3 fields"),
            std::string::npos);
  EXPECT_NE(error("FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nDATA ascii\n1 2\n")
                .find("x, y and z are required"),
            std::string::npos);
  EXPECT_NE(error("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nDATA ascii\n")
                .find("empty cloud"),
            std::string::npos);
  // 24 data bytes cannot come from 2 compressed bytes (LZF makes at most 8 of them).
  const char sizes[10] = {16, 0, 0, 0, 24, 0, 0, 0, '\xff', '\xff'};
  EXPECT_NE(error(h + "DATA binary_compressed\n" + std::string(sizes, 10))
                .find("truncated: 2 points cannot fit"),
            std::string::npos);
  const char sizes9[17] = {16, 0, 0, 0, 24, 0, 0, 0, 1,
                           2,  3, 4, 5, 6,  7, 8, 9};  // 16 claimed, 9 present
  EXPECT_NE(error(h + "DATA binary_compressed\n" + std::string(sizes9, 17))
                .find("truncated compressed data"),
            std::string::npos);
  const char corrupt[12] = {4, 0, 0,  0, 24, 0,
                            0, 0, 40, 1, 2,  3};  // a back-reference before the start
  EXPECT_NE(error(h + "DATA binary_compressed\n" + std::string(corrupt, 12))
                .find("corrupt compressed data"),
            std::string::npos);
  EXPECT_NE(error(h).find("header ends without DATA"), std::string::npos);
  EXPECT_NE(error("FIELDS x y z\nBOGUS 1\n").find(":2: unknown header key 'BOGUS'"),
            std::string::npos);
  EXPECT_FALSE(ReadPcd("/nonexistent.pcd").ok());
}

// PCL's NormalEstimation on bun0 (its stored normals ignored), radius 0.04, viewpoint (0,0,0),
// as asserted by PCL's test_normal_estimation.cpp (../shared/data/README.md), tolerance 1e-4.
TEST(NormalsReference, Bun0MatchesPcl) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "pointclouds/bun0.pcd");
  const Result<PointCloud> cloud = ReadPcd(path);
  ASSERT_TRUE(cloud.ok()) << cloud.status().message();
  ASSERT_EQ(cloud->points.size(), 397u);
  Tree t(cloud->points.size());
  ASSERT_TRUE(t.tree.Build(cloud->points).ok());
  std::vector<Normal> normals(cloud->points.size());
  EstimateNormals(t.tree, 0.04f, cloud->viewpoint, t.scratch, normals);
  const struct {
    std::size_t index;
    Eigen::Vector3f n;
  } expected[] = {{103, {0.36683175f, -0.44696972f, -0.81587529f}},
                  {200, {-0.71414840f, -0.06002361f, -0.69741613f}},
                  {140, {-0.45109111f, -0.19499126f, -0.87091631f}}};
  for (const auto& e : expected) {
    ASSERT_TRUE(normals[e.index].valid);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(normals[e.index].n[k], e.n[k], 1e-4) << e.index << "[" << k << "]";
  }
  // PCA over the whole cloud: normal ±(0.035592, 0.369596, 0.928511), curvature 0.0693136.
  std::vector<std::uint32_t> all(cloud->points.size());
  for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  const Normal whole = NormalOfPoints(cloud->points, all);
  const float sign = whole.n.z() < 0 ? -1.0f : 1.0f;
  EXPECT_NEAR(sign * whole.n.x(), 0.035592f, 1e-4);
  EXPECT_NEAR(sign * whole.n.y(), 0.369596f, 1e-4);
  EXPECT_NEAR(sign * whole.n.z(), 0.928511f, 1e-4);
  EXPECT_NEAR(whole.curvature, 0.0693136f, 1e-5);
}

}  // namespace
}  // namespace glossy::features

namespace glossy::features {
namespace {

TEST(PointCloudIo, PlyAsciiAndBinaryAndErrors) {
  const std::string header_common =
      "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string ascii =
      "ply\nformat ascii 1.0\ncomment test\n" + header_common + "1 2 3 255\n-4 5.5 6 0\n";
  std::string le = "ply\nformat binary_little_endian 1.0\n" + header_common;
  const float v[2][3] = {{1, 2, 3}, {-4, 5.5f, 6}};
  for (const auto& p : v) {
    le.append(reinterpret_cast<const char*>(p), 12);
    le.push_back('\x7f');
  }
  std::string be = "ply\nformat binary_big_endian 1.0\n" + header_common;
  for (const auto& p : v) {
    for (float f : p) {
      char b[4];
      std::memcpy(b, &f, 4);
      for (int k = 3; k >= 0; --k) be.push_back(b[k]);
    }
    be.push_back('\x7f');
  }
  for (const std::string& text : {ascii, le, be}) {
    const Result<PointCloud> c = ReadPointCloud(WriteTemp("c.ply", text));
    ASSERT_TRUE(c.ok()) << c.status().message();
    ASSERT_EQ(c->points.size(), 2u);
    EXPECT_EQ(c->points[1], Eigen::Vector3f(-4, 5.5f, 6));
  }
  auto error = [](const std::string& text) {
    const Result<PointCloud> c = ReadPly(WriteTemp("bad.ply", text));
    EXPECT_FALSE(c.ok());
    return c.ok() ? std::string() : std::string(c.status().message());
  };
  EXPECT_NE(error("plx\n").find("not a PLY file"), std::string::npos);
  EXPECT_NE(error("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float "
                  "y\nproperty float z\nend_header\n1 2 3       \n")
                .find(":9: truncated vertex list: vertex 1 of 2 ends early"),
            std::string::npos);
  EXPECT_NE(error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float "
                  "y\nend_header\n1 2\n")
                .find("x, y and z are required"),
            std::string::npos);
  EXPECT_NE(
      error("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty "
            "float y\nproperty float z\nend_header\n1234")
          .find("truncated vertex list: 3 records of at least 12 bytes cannot fit in the 4 bytes"),
      std::string::npos);
  EXPECT_NE(error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float "
                  "y\nproperty float z\nend_header\nnan 0 0\n")
                .find(":8: vertex 0 is not finite"),
            std::string::npos);
  EXPECT_NE(error("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float "
                  "y\nproperty float z\nend_header\n")
                .find("empty cloud"),
            std::string::npos);
  // Elements before the vertices are skipped; faces after them are not read for a cloud.
  const Result<PointCloud> skipped =
      ReadPly(WriteTemp("skip.ply",
                        "ply\nformat ascii 1.0\nelement camera 1\nproperty uchar a\nelement vertex "
                        "1\nproperty float x\n"
                        "property float y\nproperty float z\nelement face 1\nproperty list uchar "
                        "int vertex_indices\nend_header\n"
                        "7\n1 2 3\n3 0 0 0\n"));
  ASSERT_TRUE(skipped.ok()) << skipped.status().message();
  EXPECT_EQ(skipped->points[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_FALSE(ReadPointCloud("x.xyz").ok());
}

// Issue 17: a directory, a device or a FIFO given as a cloud is a located error (it used to
// abort with an uncaught std::ios_base::failure), for both formats.
TEST(PointCloudIo, WhatIsNoRegularFileIsALocatedError) {
  const std::string dir = TempPath("dir.pcd").string();
  std::filesystem::create_directories(dir);
  const std::string ply_dir = TempPath("dir.ply").string();
  std::filesystem::create_directories(ply_dir);
  for (const std::string& path : {dir, ply_dir}) {
    const Result<PointCloud> c = ReadPointCloud(path);
    ASSERT_FALSE(c.ok());
    EXPECT_EQ(c.status().message(), path + ": is a directory, not a point-cloud file");
  }
  const std::string zero = TempPath("zero.pcd").string();
  std::filesystem::create_symlink("/dev/zero", zero);
  const Result<PointCloud> z = ReadPcd(zero);
  ASSERT_FALSE(z.ok());
  EXPECT_NE(z.status().message().find("is a character device"), std::string_view::npos);
}

// binary_compressed: the declared size is bounded by LZF's largest expansion (264 bytes from a
// 3-byte back-reference: 88×) and the stream is checked before the memory is set aside.
TEST(PointCloudIo, CompressedSizeIsBoundedByWhatLzfCanProduce) {
  const std::string h =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2000\nHEIGHT 1\n"
      "POINTS 2000\nDATA binary_compressed\n";
  auto sizes = [](std::uint32_t compressed, std::uint32_t uncompressed) {
    std::string out(8, '\0');
    std::memcpy(out.data(), &compressed, 4);
    std::memcpy(out.data() + 4, &uncompressed, 4);
    return out;
  };
  // 100 compressed bytes can stand for at most 264 · 33 + 0 = 8712 bytes, not 24000 (a 240×
  // promise in a file that holds enough bytes for the header's POINTS).
  Result<PointCloud> c =
      ReadPcd(WriteTemp("promise.pcd", h + sizes(100, 24000) + std::string(1000, '\0')));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(
                "uncompressed size 24000 impossible: LZF makes at most 8712 bytes of 100"),
            std::string_view::npos)
      << c.status().message();
  // A stream of maximal back-references (28 KB for 2.4 MB) that breaks at its end: refused
  // before the 2.4 MB are set aside.
  const std::string big =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 200000\nHEIGHT 1\n"
      "DATA binary_compressed\n";
  std::string lzf = {'\x00', '\x00'};                                     // a literal of one byte
  while (lzf.size() < 28000) lzf += std::string{'\xe0', '\xff', '\x00'};  // 264 bytes each
  lzf += '\xe0';                                                          // cut short
  const std::string path =
      WriteTemp("bomb.pcd", big + sizes(static_cast<std::uint32_t>(lzf.size()), 2400000) + lzf);
  alloc::ScopedAllocationCounter counter;
  c = ReadPcd(path);
  const std::uint64_t bytes = counter.bytes();
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("corrupt compressed data"), std::string_view::npos)
      << c.status().message();
  EXPECT_LT(bytes, 1000000u) << "the 2.4 MB were set aside before the stream was checked";
}

// Issue 17: F 8 fields are read as double and a cloud far from 0 (UTM-like) is centred, so the
// points keep their precision; origin + point gives the file's coordinates back.
TEST(PointCloudIo, FarCloudsAreCentredAndDoubleFieldsAreNotNarrowed) {
  const Eigen::Vector3d offset(512345.678901, 5412345.123457, -12.25);
  const double xs[3][3] = {{0.001, 0.002, 0.003}, {1.5, -0.25, 0.75}, {-2.0, 0.5, 0.0}};
  std::string pcd =
      "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
      "VIEWPOINT 512345 5412345 0 1 0 0 0\nDATA binary\n";
  std::string ply =
      "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  for (const auto& x : xs) {
    for (int k = 0; k < 3; ++k) {
      const double v = offset[k] + x[k];
      char b[8];
      std::memcpy(b, &v, 8);
      pcd.append(b, 8);
      for (int j = 7; j >= 0; --j) ply.push_back(b[j]);
    }
  }
  for (const auto& [name, text] : {std::pair{"far.pcd", pcd}, std::pair{"far.ply", ply}}) {
    const Result<PointCloud> c = ReadPointCloud(WriteTemp(name, text));
    ASSERT_TRUE(c.ok()) << c.status().message();
    EXPECT_EQ(c->origin, Eigen::Vector3d(512345, 5412345, -12)) << "the box centre in whole metres";
    for (std::size_t i = 0; i < 3; ++i) {
      const Eigen::Vector3d back = c->origin + c->points[i].cast<double>();
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(back[k], offset[k] + xs[i][k], 1e-6) << name << " " << i;
    }
    // Put on another origin 100 m away, the points move by exactly that.
    const std::vector<Eigen::Vector3f> moved =
        PointsRelativeTo(*c, c->origin + Eigen::Vector3d(100, 0, 0));
    EXPECT_NEAR(moved[1].x(), xs[1][0] + 0.678901 - 100, 1e-4);
  }
  const Result<PointCloud> c = ReadPcd(WriteTemp("far.pcd", pcd));
  EXPECT_EQ(c->viewpoint, Eigen::Vector3f(0, 0, 12)) << "the viewpoint is relative to the origin";
  // A small cloud keeps origin 0 and its exact float values.
  const Result<PointCloud> near =
      ReadPly(WriteTemp("near.ply",
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty "
                        "float y\nproperty int z\n"
                        "end_header\n63.25 -1 7\n"));
  ASSERT_TRUE(near.ok()) << near.status().message();
  EXPECT_EQ(near->origin, Eigen::Vector3d::Zero());
  EXPECT_EQ(near->points[0], Eigen::Vector3f(63.25f, -1, 7)) << "any scalar type for x, y, z";
}

// Radii are checked as the float they are used in: 1e300 is inf as a float, 1e-50 is 0.
TEST(FeatureOptions, RadiiAndThresholdsAreCheckedAsFloats) {
  EXPECT_TRUE(CheckRadius(0.04f, "normal radius").ok());
  EXPECT_EQ(CheckRadius(std::numeric_limits<float>::infinity(), "normal radius").message(),
            "normal radius must be a number in (0, 10000] m, not inf");
  EXPECT_FALSE(CheckRadius(static_cast<float>(1e-50), "shot radius").ok());
  EXPECT_FALSE(CheckRadius(std::nanf(""), "shot radius").ok());
  HarrisOptions h;
  EXPECT_TRUE(Validate(h).ok());
  h.threshold = std::numeric_limits<float>::infinity();
  EXPECT_EQ(Validate(h).message(), "harris threshold must be finite, not inf");
  h.threshold = 0;
  h.radius = 2e4f;
  EXPECT_EQ(Validate(h).message(), "harris radius must be a number in (0, 10000] m, not 20000");
}

}  // namespace
}  // namespace glossy::features

namespace glossy::features {
namespace {

// The bundle the features stage holds: its storage is exactly what RequiredBytes says (Init
// fits and a byte less does not), and after Init nothing it does allocates.
TEST(CloudBundle, FitsItsRequiredBytesAndAllocatesNothingAfterInit) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector3f> pts(2000);
  for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), 0.1f * std::sin(3 * u(rng)));
  const std::size_t bytes = CloudBundle::RequiredBytes(pts.size(), 64);
  std::vector<std::byte> memory(bytes);
  alloc::Arena arena(memory);
  CloudBundle bundle;
  ASSERT_TRUE(bundle.Init(arena, pts.size(), 64).ok());
  EXPECT_LE(arena.used(), bytes);
  HarrisOptions harris;
  harris.radius = 0.1f;
  ShotDescriptor d;
  {
    testing::ScopedNoAllocation guard("cloud bundle after Init");
    ASSERT_TRUE(bundle.SetPoints(pts).ok());
    ASSERT_TRUE(bundle.ComputeNormals(0.1f, Eigen::Vector3f(0, 0, 5)).ok());
    ASSERT_TRUE(bundle.ComputeKeypoints(harris).ok());
    (void)bundle.Shot(pts[10], 0.2f, d);
  }
  EXPECT_EQ(bundle.normals().size(), pts.size());
  EXPECT_GT(bundle.keypoints().size(), 0U);
  HarrisOptions bad;
  bad.radius = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(bundle.ComputeKeypoints(bad).ok()) << "options are checked";
  // More points than the capacity are refused, not written past the storage.
  std::vector<Eigen::Vector3f> more(pts.size() + 1, Eigen::Vector3f::Zero());
  EXPECT_FALSE(bundle.SetPoints(more).ok());
  // Keypoints need normals first.
  CloudBundle fresh;
  std::vector<std::byte> memory2(CloudBundle::RequiredBytes(10, 4));
  alloc::Arena arena2(memory2);
  ASSERT_TRUE(fresh.Init(arena2, 10, 4).ok());
  ASSERT_TRUE(fresh.SetPoints(std::span(pts).first(10)).ok());
  EXPECT_EQ(fresh.ComputeKeypoints(harris).code(), ErrorCode::kFailedPrecondition);
}

}  // namespace
}  // namespace glossy::features
