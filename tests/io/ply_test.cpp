// SPDX-License-Identifier: MIT
// The one PLY reader (io/ply.hpp) with the inputs a hostile user gives it: counts the data
// cannot hold, faces too long, too many triangles, broken records; and the three formats with
// every scalar type.
#include "io/ply.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "alloc/allocation_counter.hpp"
#include "temp_path.hpp"

namespace glossy::io {
namespace {

// Binary values in either byte order.
struct Bytes {
  bool big = false;
  std::string out;
  template <class T>
  Bytes& Put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    for (std::size_t k = 0; k < sizeof(T); ++k) out.push_back(big ? b[sizeof(T) - 1 - k] : b[k]);
    return *this;
  }
};

std::string Message(const Result<PlyData>& r) {
  return r.ok() ? std::string("(no error)") : std::string(r.status().message());
}

// A vertex element of every scalar type (x double, y float, z int, the rest skipped), normals
// and faces: a quad (two triangles) and a triangle, with different list types per format.
const char* kHeaderBody =
    "comment every PLY scalar type\n"
    "element vertex 4\n"
    "property double x\nproperty float32 y\nproperty int z\nproperty char a\nproperty uchar b\n"
    "property short c\nproperty ushort d\nproperty uint e\nproperty float nx\nproperty float ny\n"
    "property float nz\nproperty list uchar float texture\n"
    "element face 2\nproperty list uchar int vertex_indices\nproperty uchar flags\n"
    "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
    "end_header\n";

const double kX[4] = {10000.123456789012, -1.5, 0.25, 3};

TEST(Ply, AsciiAndBothBinaryOrdersReadTheSameMesh) {
  std::string ascii = std::string("ply\nformat ascii 1.0\n") + kHeaderBody;
  for (int i = 0; i < 4; ++i) {
    char line[200];
    std::snprintf(line, sizeof line, "%.17g %d %d -1 255 -300 60000 4000000000 0 0 1 2 0.5 0.5\n",
                  kX[i], i + 1, -i);
    ascii += line;
  }
  ascii += "4 0 1 2 3 7\n3 3 2 1 0\n0 1\n";
  std::vector<std::string> files = {ascii};
  for (bool big : {false, true}) {
    Bytes b{big, std::string("ply\nformat ") +
                     (big ? "binary_big_endian" : "binary_little_endian") + " 1.0\n" + kHeaderBody};
    for (int i = 0; i < 4; ++i) {
      b.Put(kX[i]).Put(static_cast<float>(i + 1)).Put(static_cast<std::int32_t>(-i));
      b.Put(static_cast<std::int8_t>(-1)).Put(static_cast<std::uint8_t>(255));
      b.Put(static_cast<std::int16_t>(-300)).Put(static_cast<std::uint16_t>(60000));
      b.Put(static_cast<std::uint32_t>(4000000000u));
      b.Put(0.0f).Put(0.0f).Put(1.0f);
      b.Put(static_cast<std::uint8_t>(2)).Put(0.5f).Put(0.5f);
    }
    b.Put(static_cast<std::uint8_t>(4));
    for (std::int32_t k : {0, 1, 2, 3}) b.Put(k);
    b.Put(static_cast<std::uint8_t>(7));
    b.Put(static_cast<std::uint8_t>(3));
    for (std::int32_t k : {3, 2, 1}) b.Put(k);
    b.Put(static_cast<std::uint8_t>(0));
    b.Put(static_cast<std::int32_t>(0)).Put(static_cast<std::int32_t>(1));
    files.push_back(b.out);
  }
  for (const std::string& text : files) {
    const Result<PlyData> r = ParsePly(text, "mesh.ply");
    ASSERT_TRUE(r.ok()) << r.status().c_str();
    ASSERT_EQ(r->vertices.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      const auto& v = r->vertices[static_cast<std::size_t>(i)];
      EXPECT_EQ(v[0], kX[i]) << "float64 is read as double, not narrowed";
      EXPECT_EQ(v[1], i + 1);
      EXPECT_EQ(v[2], -i);
    }
    ASSERT_EQ(r->normals.size(), 4u);
    EXPECT_EQ(r->normals[2][2], 1.0f);
    EXPECT_TRUE(r->has_face_element);
    const std::vector<std::array<std::uint32_t, 3>> expected = {{0, 1, 2}, {0, 2, 3}, {3, 2, 1}};
    EXPECT_EQ(r->triangles, expected) << "the quad is fanned from its first vertex";
    PlyReadOptions no_faces;
    no_faces.faces = false;
    const Result<PlyData> cloud = ParsePly(text, "cloud.ply", no_faces);
    ASSERT_TRUE(cloud.ok()) << cloud.status().c_str();
    EXPECT_EQ(cloud->vertices.size(), 4u);
    EXPECT_TRUE(cloud->triangles.empty());
  }
}

TEST(Ply, ElementCountsAreCheckedAgainstTheFileBeforeAllocating) {
  // 60 million vertices declared in a 150-byte file: refused without setting memory aside.
  const std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 60000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n0123456789";
  alloc::ScopedAllocationCounter counter;
  Result<PlyData> r = ParsePly(binary, "big.ply");
  EXPECT_LT(counter.bytes(), 64u << 10) << "allocated before checking the count";
  EXPECT_EQ(Message(r), "big.ply: byte " + std::to_string(binary.size() - 10) +
                            ": truncated vertex list: 60000000 records of at least 12 bytes "
                            "cannot fit in the 10 bytes after the header");
  // ascii: at least 2 bytes per value (3 values × 2 vertices need 12, 11 present).
  r = ParsePly(
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n1 2 3\n4 5 6",
      "a.ply");
  EXPECT_TRUE(r.ok()) << "the last value needs no separator: " << Message(r);
  r = ParsePly(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n1 2 3\n4 5 6\n",
      "a.ply");
  EXPECT_EQ(Message(r),
            "a.ply:3: truncated vertex list: 3 records of at least 6 bytes cannot fit in the 12 "
            "bytes after the header");
  // The faces count too, after the vertices.
  r = ParsePly(
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty uchar x\n"
      "property uchar y\nproperty uchar z\nelement face 1000000\n"
      "property list uchar uint vertex_indices\nend_header\nabc",
      "f.ply");
  EXPECT_NE(Message(r).find("truncated face list: 1000000 records"), std::string::npos)
      << Message(r);
  // A count of records with no properties would loop without reading anything.
  r = ParsePly("ply\nformat ascii 1.0\nelement nothing 18446744073709551615\nend_header\n",
               "n.ply");
  EXPECT_EQ(Message(r),
            "n.ply:3: element 'nothing' has 18446744073709551615 records but no properties");
  r = ParsePly("ply\nformat ascii 1.0\nelement vertex 18446744073709551616\nend_header\n", "n.ply");
  EXPECT_NE(Message(r).find("n.ply:3: element needs a name and a count"), std::string::npos);
  r = ParsePly(
      "ply\nformat ascii 1.0\nelement vertex 100000000\nproperty float x\nproperty float "
      "y\nproperty float z\nend_header\n",
      "n.ply");
  EXPECT_EQ(Message(r), "n.ply:3: 100000000 vertices exceed the limit of 67108864");
}

TEST(Ply, LongFacesAndTooManyTrianglesAreRefusedWithTheFace) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\n";
  Bytes vertices;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) vertices.Put(v);
  // Face 1 has 65 vertices (the limit is 64): refused naming face 1 and its byte.
  Bytes faces;
  faces.Put(static_cast<std::uint8_t>(3)).Put(0).Put(1).Put(2);
  faces.Put(static_cast<std::uint8_t>(65));
  for (int k = 0; k < 65; ++k) faces.Put(k % 3);
  std::string text =
      header + "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
  const std::size_t face1 = text.size() + vertices.out.size() + 13;
  text += vertices.out + faces.out;
  Result<PlyData> r = ParsePly(text, "m.ply");
  EXPECT_EQ(Message(r), "m.ply: byte " + std::to_string(face1) +
                            ": face 1 has 65 vertices (at most 64 allowed)");
  // 1000-vertex faces (the hostile 20 MB mesh) stop at the first face.
  r = ParsePly(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list ushort int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n1000 " +
          std::string(2000, '0'),
      "m.ply");
  EXPECT_EQ(Message(r), "m.ply:13: face 0 has 1000 vertices (at most 64 allowed)");
  r = ParsePly(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n",
      "m.ply");
  EXPECT_EQ(Message(r), "m.ply:13: face 0 has 2 vertices (at least 3 needed)");
  // 64-vertex faces (62 triangles each): the face that passes kMaxMeshTriangles is named.
  const std::size_t per_face = kMaxFaceVertices - 2;
  const std::size_t count = kMaxMeshTriangles / per_face + 1;
  std::string big =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face " +
      std::to_string(count) + "\nproperty list uchar uchar vertex_indices\nend_header\n";
  big += vertices.out;
  std::string face(1, static_cast<char>(kMaxFaceVertices));
  for (std::size_t k = 0; k < kMaxFaceVertices; ++k) face.push_back(static_cast<char>(k % 3));
  for (std::size_t f = 0; f < count; ++f) big += face;
  r = ParsePly(big, "many.ply");
  EXPECT_NE(Message(r).find(": face " + std::to_string(count - 1) +
                            ": the mesh exceeds the limit of 4194304 triangles"),
            std::string::npos)
      << Message(r);
}

TEST(Ply, BrokenRecordsNameTheLineOrByte) {
  const std::string h =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
      "property float y\nproperty float z\n";
  auto error = [](const std::string& text) { return Message(ParsePly(text, "b.ply")); };
  EXPECT_EQ(error(h + "end_header\n1 2 3\n4 five 6\n"), "b.ply:9: 'five' is not a number");
  EXPECT_EQ(error(h + "end_header\n1 2 3\n4 5    \n"),
            "b.ply:9: too few values for vertex 1 (2 on the line)");
  EXPECT_EQ(error(h + "end_header\n1 2 3\n4 5 6 7\n"),
            "b.ply:9: 1 values more than the properties of vertex 1");
  EXPECT_EQ(error(h + "end_header\n1 2 3           \n"),
            "b.ply:9: truncated vertex list: vertex 1 of 2 ends early");
  EXPECT_EQ(error(h + "end_header\n1 2 3\nnan 0 0\n"),
            "b.ply:9: vertex 1 is not finite (NaN or inf)");
  EXPECT_EQ(error(h + "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                      "0 0 0\n1 0 0\n3 0 1 2\n"),
            "b.ply:12: face 0: vertex index 2 outside the 2 vertices");
  EXPECT_EQ(error(h + "element face 1\nproperty list char int vertex_indices\nend_header\n"
                      "0 0 0\n1 0 0\n-3 0 1 2\n"),
            "b.ply:12: list length '-3' is not a non-negative integer");
  EXPECT_EQ(error("plx\n"), "b.ply:1: not a PLY file (no 'ply' line)");
  EXPECT_EQ(error("ply\nformat binary_middle_endian 1.0\n"),
            "b.ply:2: unknown format 'binary_middle_endian'");
  EXPECT_EQ(error("ply\nformat ascii 2.0\n"), "b.ply:2: format needs a name and version 1.0");
  EXPECT_EQ(error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n"),
            "b.ply:4: unknown property type 'float128'");
  EXPECT_EQ(error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\n"),
            "b.ply:5: property 'x' repeated");
  EXPECT_EQ(error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n"),
            "b.ply:3: vertex properties x, y and z are required");
  EXPECT_EQ(error("ply\nformat ascii 1.0\nelement vertex 1\n"),
            "b.ply:3: header ends without end_header");
  EXPECT_EQ(error("ply\nformat ascii 1.0\nbogus\n"), "b.ply:3: unknown header keyword 'bogus'");
  // Binary: a list longer than the bytes left, a negative length, a record cut short.
  const std::string hb =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list char int vertex_indices\nend_header\n";
  Bytes b;
  b.Put(0.f).Put(0.f).Put(0.f).Put(static_cast<std::int8_t>(-3));
  EXPECT_EQ(error(hb + b.out),
            "b.ply: byte " + std::to_string(hb.size() + 12) + ": face 0: negative list length -3");
  Bytes c;
  c.Put(0.f).Put(0.f).Put(0.f).Put(static_cast<std::int8_t>(3)).Put(0);
  EXPECT_EQ(error(hb + c.out), "b.ply: byte " + std::to_string(hb.size() + 13) +
                                   ": truncated face list: face 0 of 1 ends early");
}

TEST(Ply, ReadPlyRefusesWhatIsNoRegularFile) {
  const Result<PlyData> r = ReadPly(testing::TestTempDir().string(), "mesh");
  EXPECT_NE(Message(r).find("is a directory, not a mesh file"), std::string::npos) << Message(r);
  const std::string path = testing::TempPath("ok.ply").string();
  std::ofstream(path) << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\n1 2 3\n";
  const Result<PlyData> ok = ReadPly(path, "mesh");
  ASSERT_TRUE(ok.ok()) << Message(ok);
  EXPECT_EQ(ok->vertices[0][2], 3.0);
  EXPECT_FALSE(ok->has_face_element);
}

}  // namespace
}  // namespace glossy::io
