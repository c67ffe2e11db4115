// SPDX-License-Identifier: MIT
// Mesh files for the world (sim/world.hpp ReadMesh): PLY through the one PLY reader (io/ply.hpp)
// and OBJ, with the same bounds on face size and triangle count.
#include <charconv>
#include <cmath>
#include <filesystem>
#include <string_view>

#include "hal/sim/world.hpp"
#include "io/file.hpp"
#include "io/ply.hpp"

namespace glossy::hal::sim {
namespace {

Status MeshError(const std::string& path, const char* what, std::size_t line) {
  return Status::Error(ErrorCode::kParseError, "%s:%zu: %s", path.c_str(), line, what);
}

// The next blank-separated word of `line` from `*at`, or an empty view at its end.
std::string_view NextWord(std::string_view line, std::size_t* at) {
  std::size_t i = *at;
  while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
  const std::size_t start = i;
  while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
  *at = i;
  return line.substr(start, i - start);
}

// OBJ: `v x y z` vertices and `f i j k …` faces (1-based, negative counts from the end,
// `i/t/n` forms); other statements are ignored. Faces are fanned into triangles.
Status ReadObj(const std::string& path, std::string_view text, std::vector<Vec3>& corners) {
  std::vector<Vec3> vertices;
  std::size_t pos = 0, n = 0;
  long idx[io::kMaxFaceVertices];
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++n;
    std::size_t at = 0;
    const std::string_view tag = NextWord(line, &at);
    if (tag == "v") {
      double x[3];
      for (double& c : x) {
        std::string_view w = NextWord(line, &at);
        if (w.size() > 1 && w[0] == '+') w.remove_prefix(1);  // from_chars takes no '+'
        const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), c);
        if (w.empty() || ec != std::errc() || end != w.data() + w.size() || !std::isfinite(c)) {
          return MeshError(path, "vertex needs three finite numbers", n);
        }
      }
      vertices.emplace_back(x[0], x[1], x[2]);
    } else if (tag == "f") {
      std::size_t count = 0;
      for (std::string_view w = NextWord(line, &at); !w.empty(); w = NextWord(line, &at)) {
        if (count == io::kMaxFaceVertices) {
          return MeshError(path, "face has more than 64 vertices", n);
        }
        const std::string_view number = w.substr(0, w.find('/'));
        long i = 0;
        const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), i);
        if (number.empty() || ec != std::errc() || end != number.data() + number.size()) {
          return MeshError(path, "face index is not an integer", n);
        }
        const long vertex_count = static_cast<long>(vertices.size());
        if (i < 0 && i >= -vertex_count) i = vertex_count + i + 1;
        if (i < 1 || i > vertex_count) return MeshError(path, "face index out of range", n);
        idx[count++] = i - 1;
      }
      if (count < 3) return MeshError(path, "face needs at least three vertices", n);
      if (corners.size() / 3 + (count - 2) > io::kMaxMeshTriangles) {
        return MeshError(path, "mesh exceeds the limit of 4194304 triangles", n);
      }
      for (std::size_t k = 1; k + 1 < count; ++k) {
        corners.push_back(vertices[static_cast<std::size_t>(idx[0])]);
        corners.push_back(vertices[static_cast<std::size_t>(idx[k])]);
        corners.push_back(vertices[static_cast<std::size_t>(idx[k + 1])]);
      }
    }
  }
  return Status::Ok();
}

Status ReadPlyMesh(const std::string& path, std::string_view text, std::vector<Vec3>& corners) {
  Result<io::PlyData> ply = io::ParsePly(text, path);
  if (!ply.ok()) return ply.status();
  if (!ply->has_face_element) {
    return Status::Error(ErrorCode::kParseError, "%s: no face element", path.c_str());
  }
  corners.reserve(corners.size() + 3 * ply->triangles.size());
  for (const auto& t : ply->triangles) {
    for (const std::uint32_t i : t) {
      const auto& v = ply->vertices[i];
      corners.emplace_back(v[0], v[1], v[2]);
    }
  }
  return Status::Ok();
}

}  // namespace

Status ReadMesh(const std::string& path, std::vector<Vec3>& corners) {
  const std::string ext = std::filesystem::path(path).extension().string();
  const bool obj = ext == ".obj" || ext == ".OBJ", ply = ext == ".ply" || ext == ".PLY";
  if (!obj && !ply) {
    return Status::Error(ErrorCode::kInvalidArgument, "%s: unknown mesh format (use .ply or .obj)",
                         path.c_str());
  }
  Result<std::string> text = io::ReadRegularFile(path, io::kMaxGeometryFileBytes, "mesh");
  if (!text.ok()) return text.status();
  Status s = obj ? ReadObj(path, *text, corners) : ReadPlyMesh(path, *text, corners);
  if (s.ok() && corners.empty())
    return Status::Error(ErrorCode::kParseError, "%s: mesh has no triangles", path.c_str());
  return s;
}

}  // namespace glossy::hal::sim
