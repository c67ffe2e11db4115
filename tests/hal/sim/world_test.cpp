// SPDX-License-Identifier: MIT
#include "hal/sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "temp_path.hpp"

namespace glossy::hal::sim {
namespace {

using glossy::testing::TempPath;

World Parse(const std::string& text, Status* status = nullptr) {
  World w;
  Status s = ParseWorld(text, "test.json", "/nonexistent", w);
  if (status != nullptr)
    *status = s;
  else
    EXPECT_TRUE(s.ok()) << s.c_str();
  return w;
}

std::string One(const std::string& object) {
  return R"({"bounds": {"min": [-10, -10, -10], "max": [10, 10, 10]}, "objects": [)" + object +
         "]}";
}

double CastDistance(const World& w, Vec3 o, Vec3 d, double max_range = 100) {
  RayHit hit;
  return w.Cast(o, d.normalized(), max_range, hit) ? hit.distance_m : -1;
}

TEST(World, PrimitivesGiveAnalyticDistances) {
  EXPECT_NEAR(CastDistance(Parse(One(R"({"type":"plane","point":[0,0,3],"normal":[0,0,-1]})")),
                           {0, 0, 1}, {0, 0, 1}),
              2.0, 1e-12);
  EXPECT_NEAR(CastDistance(Parse(One(R"({"type":"plane","point":[0,0,3],"normal":[0,0,-1]})")),
                           {0, 0, 1}, {1, 0, 1}),
              2.0 * std::sqrt(2.0), 1e-12);
  const World sphere = Parse(One(R"({"type":"sphere","center":[5,0,0],"radius":1})"));
  EXPECT_NEAR(CastDistance(sphere, {0, 0, 0}, {1, 0, 0}), 4.0, 1e-12);
  EXPECT_NEAR(CastDistance(sphere, {5, 0, 0}, {0, 1, 0}), 1.0, 1e-12);  // from inside
  EXPECT_LT(CastDistance(sphere, {0, 2, 0}, {1, 0, 0}), 0);
  const World box = Parse(One(R"({"type":"box","center":[3,0,0],"size":[2,2,2],"yaw_deg":45})"));
  EXPECT_NEAR(CastDistance(box, {0, 0, 0}, {1, 0, 0}), 3.0 - std::sqrt(2.0), 1e-12);
  const World wall =
      Parse(One(R"({"type":"cylinder_wall","center":[1,0],"radius":3.5,"z_min":0,"z_max":3})"));
  EXPECT_NEAR(CastDistance(wall, {1, 0, 1}, {0, 1, 0}), 3.5, 1e-12);
  EXPECT_NEAR(CastDistance(wall, {0, 0, 1}, {1, 0, 0}), 4.5, 1e-12);
  EXPECT_LT(CastDistance(wall, {1, 0, -1}, {0, 1, 0}), 0);  // above the wall's top
  const World cyl =
      Parse(One(R"({"type":"cylinder","center":[0,0,2],"radius":0.5,"height":2,"axis":[0,0,1]})"));
  EXPECT_NEAR(CastDistance(cyl, {3, 0, 2}, {-1, 0, 0}), 2.5, 1e-12);    // side
  EXPECT_NEAR(CastDistance(cyl, {0.2, 0, -1}, {0, 0, 1}), 2.0, 1e-12);  // top cap at z = 1
  EXPECT_LT(CastDistance(cyl, {3, 0, 3.5}, {-1, 0, 0}), 0);             // below the bottom cap
}

TEST(World, NormalFacesTheRayAndRangeLimitHolds) {
  const World w = Parse(One(R"({"type":"plane","point":[0,0,3],"normal":[0,0,1]})"));
  RayHit hit;
  ASSERT_TRUE(w.Cast({0, 0, 0}, {0, 0, 1}, 10, hit));
  EXPECT_NEAR(hit.normal.z(), -1.0, 1e-12);
  EXPECT_FALSE(w.Cast({0, 0, 0}, {0, 0, 1}, 2.9, hit));
}

// Writes a closed box as an OBJ and compares mesh ray casts against the box primitive.
TEST(World, MeshMatchesPrimitiveAndBvhMatchesBruteForce) {
  const std::filesystem::path dir = TempPath("world_test");
  std::filesystem::create_directories(dir);
  {
    std::ofstream obj(dir / "cube.obj");
    obj << "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
           "f 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\n";
  }
  World mesh;
  ASSERT_TRUE(
      ParseWorld(One(R"({"type":"mesh","file":"cube.obj","position":[3,0,0],"yaw_deg":30})"),
                 "t.json", dir.string(), mesh)
          .ok());
  const World box = Parse(One(R"({"type":"box","center":[3,0,0],"size":[2,2,2],"yaw_deg":30})"));
  EXPECT_EQ(mesh.TriangleCount(), 12U);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 o(u(rng), u(rng) * 3, u(rng) * 3);
    const Vec3 d = (Vec3(3, 0, 0) + Vec3(u(rng), u(rng), u(rng)) * 1.5 - o).normalized();
    const double a = CastDistance(mesh, o, d), b = CastDistance(box, o, d);
    ASSERT_EQ(a < 0, b < 0) << i;
    if (a >= 0) {
      EXPECT_NEAR(a, b, 1e-9);
      ++hits;
    }
  }
  EXPECT_GT(hits, 1000);

  // A random triangle soup: BVH traversal against testing every triangle.
  std::vector<Vec3> corners;
  for (int t = 0; t < 3000; ++t) {
    const Vec3 c(u(rng) * 5, u(rng) * 5, u(rng) * 5);
    for (int k = 0; k < 3; ++k) corners.push_back(c + 0.3 * Vec3(u(rng), u(rng), u(rng)));
  }
  TriangleMesh soup;
  soup.Build(corners);
  for (int i = 0; i < 500; ++i) {
    const Vec3 o(u(rng) * 6, u(rng) * 6, u(rng) * 6);
    const Vec3 d = Vec3(u(rng), u(rng), u(rng)).normalized();
    double best = -1;
    for (std::size_t t = 0; t < corners.size(); t += 3) {
      TriangleMesh one;
      one.Build({corners[t], corners[t + 1], corners[t + 2]});
      RayHit h;
      if (one.Cast(o, d, 100, h) && (best < 0 || h.distance_m < best)) best = h.distance_m;
    }
    RayHit h;
    const double got = soup.Cast(o, d, 100, h) ? h.distance_m : -1;
    ASSERT_NEAR(got, best, 1e-9) << i;
  }
}

TEST(World, ErrorsNameTheFileAndPath) {
  Status s;
  Parse(One(R"({"type":"sphere","center":[0,0,0],"radius":-1})"), &s);
  EXPECT_EQ(s.message(), "test.json: objects[0].radius: must be positive");
  Parse(One(R"({"type":"sphere","center":[0,0],"radius":1})"), &s);
  EXPECT_EQ(s.message(), "test.json: objects[0].center: must be an array of 3 numbers");
  Parse(One(R"({"type":"torus"})"), &s);
  EXPECT_NE(s.message().find("objects[0].type: unknown type"), std::string_view::npos);
  Parse(One(R"({"type":"plane","point":[0,0,0],"normal":[0,0,1],"colour":3})"), &s);
  EXPECT_EQ(s.message(), "test.json: objects[0].colour: unknown key");
  Parse(One(R"({"type":"mesh","file":"missing.ply"})"), &s);
  EXPECT_NE(s.message().find("objects[0].file: /nonexistent/missing.ply: cannot open"),
            std::string_view::npos)
      << s.c_str();
  Parse("{not json", &s);
  EXPECT_EQ(s.message(),
            "test.json:1:3: invalid JSON: syntax error while parsing object key - invalid literal; "
            "last read: '{no'; expected string literal");
  Parse(
      R"({"bounds": {"min": [0,0,0], "max": [1,1,1]}, "start": {"position": [5,5,5]}, "objects": []})",
      &s);
  EXPECT_EQ(s.message(), "test.json: start.position: must lie inside bounds");
}

// Issue 17: worlds a hostile user may write.
TEST(World, RefusesAStartInsideASolidAbsurdSizesAndRepeatedKeys) {
  Status s;
  Parse(R"({"bounds": {"min": [-5,-5,-5], "max": [5,5,5]}, "start": {"position": [1,1,1]},
            "objects": [{"type":"sphere","center":[0,0,0],"radius":0.5},
                        {"type":"box","center":[1,1,1.5],"size":[2,2,2],"yaw_deg":30}]})",
        &s);
  EXPECT_EQ(s.message(),
            "test.json: start.position: the vehicle would start inside the box objects[1]");
  // No start: the default, the origin, is checked too.
  Parse(One(R"({"type":"sphere","center":[0,0,0.2],"radius":0.5})"), &s);
  EXPECT_EQ(s.message(),
            "test.json: start.position (default [0, 0, 0]): the vehicle would start inside the "
            "sphere objects[0]");
  Parse(One(R"({"type":"cylinder","center":[0,0,0],"radius":0.2,"height":1,"axis":[1,0,0]})"), &s);
  EXPECT_NE(s.message().find("inside the cylinder objects[0]"), std::string_view::npos)
      << s.c_str();
  Parse(R"({"bounds": {"min": [1,1,1], "max": [5,5,5]}, "objects": []})", &s);
  EXPECT_EQ(s.message(), "test.json: start.position: (default [0, 0, 0]) must lie inside bounds");
  Parse(One(R"({"type":"sphere","center":[5,0,0],"radius":1e300})"), &s);
  EXPECT_EQ(s.message(), "test.json: objects[0].radius: must lie within +-1e6 (m or deg)");
  Parse(One(R"({"type":"sphere","center":[5,0,0],"radius":1e999})"), &s);
  EXPECT_NE(s.message().find("test.json:1:"), std::string_view::npos) << s.c_str();
  EXPECT_NE(s.message().find("number overflow"), std::string_view::npos) << s.c_str();
  Parse(One(R"({"type":"sphere","center":[5,0,0],"radius":1,"radius":2})"), &s);
  EXPECT_EQ(s.message(), "test.json: duplicate key \"radius\" in the object at .objects[0]");
  Parse(std::string(100000, '['), &s);
  EXPECT_NE(s.message().find("nested deeper than 64"), std::string_view::npos) << s.c_str();
  Parse(One(R"({"type":"plane","point":[0,0,0],"normal":[0,0,1],")" + std::string(100000, 'k') +
            R"(":3})"),
        &s);
  EXPECT_LT(s.message().size(), 150U);
  EXPECT_NE(s.message().find("kkk... (100000 bytes): unknown key"), std::string_view::npos);
}

TEST(World, BadMeshFilesGiveLineNumbers) {
  const std::filesystem::path dir = TempPath("world_test");
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nf 1 2 7\n";
    std::ofstream(dir / "trunc.ply")
        << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
           "property float y\nproperty float z\nelement face 1\n"
           "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n";
  }
  std::vector<Vec3> c;
  Status s = ReadMesh((dir / "bad.obj").string(), c);
  EXPECT_NE(s.message().find("bad.obj:3: face index out of range"), std::string_view::npos)
      << s.c_str();
  s = ReadMesh((dir / "trunc.ply").string(), c);
  EXPECT_NE(s.message().find("truncated vertex list"), std::string_view::npos) << s.c_str();
}

TEST(World, TankWorldLoads) {
  World w;
  const std::string path = std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json";
  ASSERT_TRUE(LoadWorld(path, w).ok());
  EXPECT_EQ(w.name, "tank");
  EXPECT_GT(w.TriangleCount(), 100U);  // the ladder
  // Looking north along the tank's y axis at ladder height hits the ladder before the wall.
  const double d = CastDistance(w, {-0.25, 0, 1.5}, {0, 1, 0});  // a rail
  EXPECT_NEAR(d, 3.39, 1e-3);
  EXPECT_NEAR(CastDistance(w, {0, 0, 0.8}, {0, -1, 0}), 3.5, 1e-9);
}

TEST(World, TankWaterColumnIsTheSurfaceToTheFloor) {
  World w;
  ASSERT_TRUE(LoadWorld(std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json", w).ok());
  const WaterColumnExtent water = WaterColumn(w);
  EXPECT_EQ(water.surface_z_m, 0.0);  // bounds start at −0.5 m: the surface is z = 0
  EXPECT_NEAR(water.floor_z_m, 3.0, 1e-9);
  // Without anything below, the floor is the bounds' bottom; a world below the surface starts
  // its water at its bounds.
  const World empty = Parse(R"({"bounds": {"min": [-1,-1,0.5], "max": [1,1,4]}, "start":
      {"position": [0,0,1]}, "objects": []})");
  EXPECT_EQ(WaterColumn(empty).surface_z_m, 0.5);
  EXPECT_EQ(WaterColumn(empty).floor_z_m, 4.0);
}

// The harbour (config/worlds/harbour.json), x north, y east, z down: a basin 0 … 3 m deep closed
// by a quay wall (x ≥ 3.5), sheet-pile walls (|y| ≥ 3.9) and a rubble breakwater sloping 2:1
// (z = 2 (x + 4.4)); a floor sloping towards the quay (z = 2.8 + 0.06 x) with a 0.3 m rubble step
// along the quay's foot; a pier deck above the water on two rows of three pilings (radius 0.15 m
// at x = 1, 2, 3 and y = 2, 3), a ladder on the quay, a boulder, a crate and a fallen pipe.
TEST(World, HarbourWorldGivesAnalyticDistances) {
  World w;
  ASSERT_TRUE(LoadWorld(std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/harbour.json", w).ok());
  EXPECT_EQ(w.name, "harbour");
  EXPECT_EQ(w.TriangleCount(), 120U);  // the ladder
  const Vec3 start = w.start_position;
  ASSERT_EQ(start, Vec3(0, 0, 0.7));
  // Down from the start: the sloping floor at z = 2.8 there.
  EXPECT_NEAR(CastDistance(w, start, {0, 0, 1}), 2.8 - 0.7, 1e-9);
  EXPECT_NEAR(CastDistance(w, {2.0, -3.0, 1.0}, {0, 0, 1}), 2.8 + 0.06 * 2.0 - 1.0, 1e-9);
  EXPECT_NEAR(CastDistance(w, {-3.0, 0.5, 1.0}, {0, 0, 1}), 2.8 - 0.06 * 3.0 - 1.0, 1e-9);
  // The rubble step at the quay's foot (top at 2.7 m).
  EXPECT_NEAR(CastDistance(w, {3.1, -1.0, 1.0}, {0, 0, 1}), 1.7, 1e-9);
  // The enclosure seen horizontally from the start: the quay face 3.5 m north, the sheet piles
  // 3.9 m east and west, the breakwater's slope south at x = (z − 8.8) / 2.
  EXPECT_NEAR(CastDistance(w, start, {1, 0, 0}), 3.5, 1e-9);
  EXPECT_NEAR(CastDistance(w, start, {0, -1, 0}), 3.9, 1e-9);
  EXPECT_NEAR(CastDistance(w, start, {0, 1, 0}), 3.9, 1e-9);
  EXPECT_NEAR(CastDistance(w, start, {-1, 0, 0}), (8.8 - 0.7) / 2, 1e-9);
  EXPECT_NEAR(CastDistance(w, {0, 0, 2.0}, {-1, 0, 0}), (8.8 - 2.0) / 2, 1e-9);
  RayHit hit;
  ASSERT_TRUE(w.Cast({0, 0, 2.0}, {-1, 0, 0}, 8.0, hit));
  EXPECT_NEAR(hit.normal.dot(Vec3(2, 0, -1).normalized()), 1.0, 1e-12);
  // Pilings: along a row from the west, and obliquely from the start past the first row.
  EXPECT_NEAR(CastDistance(w, {-1.0, 2.0, 1.5}, {1, 0, 0}), 2.0 - 0.15, 1e-9);
  EXPECT_NEAR(CastDistance(w, {1.0, 0.0, 1.5}, {0, 1, 0}), 2.0 - 0.15, 1e-9);
  EXPECT_NEAR(CastDistance(w, start, {2, 3, 0}), std::sqrt(13.0) - 0.15, 1e-9);
  // Between the rows, looking north: the quay face (or the ladder's rail where it stands).
  EXPECT_NEAR(CastDistance(w, {-1.0, 2.5, 1.5}, {1, 0, 0}), 4.5, 1e-9);
  EXPECT_NEAR(CastDistance(w, {0, 0.25, 1.5}, {1, 0, 0}), 3.39, 1e-9);
  // Up under the pier: the deck's underside just above the water (z = −0.05).
  EXPECT_NEAR(CastDistance(w, {1.5, 2.5, 1.0}, {0, 0, -1}), 1.05, 1e-9);
  // The beams of the sonar (at most 8 m) find a wall wherever they look horizontally, so no
  // beam clears water beyond the basin.
  for (int k = 0; k < 72; ++k) {
    const double a = k * 5.0 * std::acos(-1.0) / 180.0;
    EXPECT_GT(CastDistance(w, {0.5, 0, 0.7}, {std::cos(a), std::sin(a), 0.01}, 8.0), 0) << k;
  }
  // The water column: the surface and the deepest floor, 3.0 m beside the quay under the pier.
  const WaterColumnExtent water = WaterColumn(w);
  EXPECT_EQ(water.surface_z_m, 0.0);
  EXPECT_GT(water.floor_z_m, 2.98);
  EXPECT_LE(water.floor_z_m, 2.8 + 0.06 * 3.5 + 1e-9);
}

}  // namespace
}  // namespace glossy::hal::sim
