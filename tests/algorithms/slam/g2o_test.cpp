// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unordered_map>

#include "shared_data.hpp"
#include "slam/g2o_io.hpp"
#include "slam/solver.hpp"
#include "slam_fixture.hpp"
#include "temp_path.hpp"

namespace glossy::slam {
namespace {

using glossy::testing::TempPath;

using testing::Solved;
using testing::SolveFile;

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = TempPath("g2o_test_" + name);
  std::ofstream(path) << text;
  return path.string();
}

const char* kInfo = " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";

std::string ErrorOf(const std::string& text) {
  const Result<G2oGraph> r = ReadG2o(WriteTemp("bad.g2o", text));
  EXPECT_FALSE(r.ok());
  return r.ok() ? std::string() : std::string(r.status().message());
}

TEST(G2o, BadInputNamesTheLine) {
  const std::string v0 = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
  const std::string v1 = "VERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n";
  EXPECT_NE(ErrorOf(v0 + "VERTEX_SE3:QUAT 1 1 0 0 0 0\n").find(":2: expected 7 numbers, found 5"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + "VERTEX_XYZ 3 1 2 3\n").find(":2: unknown tag 'VERTEX_XYZ'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + v1 + "EDGE_SE3:QUAT 0 7 1 0 0 0 0 0 1" + kInfo + "\n")
                .find(":3: edge to missing vertex 7"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + "VERTEX_SE3:QUAT 1 nan 0 0 0 0 0 1\n").find(":2: non-finite value 'nan'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + "VERTEX_SE3:QUAT 1 1x 0 0 0 0 0 1\n").find(":2: '1x' is not a number"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + v1 +
                    "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0 0 0 0 0 -1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n")
                .find(":3: information matrix is not positive definite"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + v0).find(":2: duplicate vertex 0"), std::string::npos);
  EXPECT_NE(ErrorOf(v0 + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 2\n").find(":2: quaternion norm"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 1 5\n").find(":2: unexpected trailing '5'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(v0 + v1 + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0\n")
                .find(":3: information: expected 21"),
            std::string::npos);
  EXPECT_NE(ErrorOf("").find("no vertices"), std::string::npos);
  EXPECT_FALSE(ReadG2o("/nonexistent/x.g2o").ok());
}

// Issue 17: a directory or a device is refused by name and never read.
TEST(G2o, NonRegularFilesAreRefused) {
  Result<G2oGraph> dir = ReadG2o(glossy::testing::TestTempDir().string());
  ASSERT_FALSE(dir.ok());
  EXPECT_NE(dir.status().message().find("is a directory, not a pose-graph file"),
            std::string_view::npos)
      << dir.status().c_str();
  Result<G2oGraph> dev = ReadG2o("/dev/zero");
  ASSERT_FALSE(dev.ok());
  EXPECT_NE(dev.status().message().find("is a character device"), std::string_view::npos);
}

TEST(G2o, RoundTripThroughWrite) {
  const std::string text =
      "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 5 1 2 3 0 0 0.6 0.8\n"
      "EDGE_SE3:QUAT 0 5 1 2 3 0 0 0.6 0.8" +
      std::string(kInfo) + "\n";
  const Result<G2oGraph> g = ReadG2o(WriteTemp("a.g2o", text));
  ASSERT_TRUE(g.ok()) << g.status().message();
  std::vector<Pose3> poses = {g->vertices[0].pose, g->vertices[1].pose};
  const std::string out = WriteTemp("b.g2o", "");
  ASSERT_TRUE(WriteG2o(out, *g, poses).ok());
  const Result<G2oGraph> back = ReadG2o(out);
  ASSERT_TRUE(back.ok());
  ASSERT_EQ(back->vertices.size(), 2u);
  EXPECT_EQ(back->vertices[1].id, 5u);
  EXPECT_LT((back->vertices[1].pose.t - Vec3(1, 2, 3)).norm(), 1e-15);
  EXPECT_LT((back->edges[0].information - Mat6::Identity()).norm(), 1e-15);
}

TEST(G2oReference, SmallGrid3DMatchesTheReferenceOptimum) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "posegraphs/smallGrid3D.g2o");
  const Solved s = SolveFile(path);
  EXPECT_NEAR(s.final_chi2, 1025.4, 1025.4e-3) << "initial " << s.initial_chi2;
}

TEST(G2oReference, ParkingGarageMatchesTheReferenceAndSeSyncBound) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "posegraphs/parking-garage.g2o");
  const Solved s = SolveFile(path);
  EXPECT_NEAR(s.final_chi2, 1.2684, 1.2684e-3) << "initial " << s.initial_chi2;
  // SE-Sync certifies f* = 1.263 as the global optimum of its objective: no pose set is below.
  EXPECT_GE(s.se_sync, 1.263) << s.se_sync;
  EXPECT_LE(s.se_sync, 1.263 * 1.005) << s.se_sync;
}

TEST(G2oReference, Sphere2500MatchesTheReferenceOptimum) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "posegraphs/sphere2500.g2o");
  const Solved s = SolveFile(path);
  EXPECT_NEAR(s.final_chi2, 1351.2, 1351.2e-3) << "initial " << s.initial_chi2;
  EXPECT_GE(s.se_sync, 1.687e3 * (1 - 5e-4)) << "below SE-Sync's certified optimum";
}

}  // namespace
}  // namespace glossy::slam
