// SPDX-License-Identifier: MIT
#include "features/point_cloud_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "io/file.hpp"
#include "io/ply.hpp"

namespace glossy::features {
namespace {

struct Field {
  std::string name;
  int size = 0;
  char type = 'F';
  int count = 1;
  std::size_t offset = 0;  // within a point record (binary), or token index (ascii)
};

Status Error(const std::string& path, const std::string& where, const std::string& what) {
  return Status::Error(ErrorCode::kParseError, "%s:%s: %s", path.c_str(), where.c_str(),
                       what.c_str());
}

// The most bytes an LZF stream of `n` bytes can produce. Its tokens are a literal run (1 + k
// bytes give k), a short back-reference (2 bytes give at most 8) and a long one (ctrl, length,
// offset: 3 bytes give at most 7 + 255 + 2 = 264), so at most 88 bytes per input byte.
std::uint64_t LzfMaxOutput(std::uint64_t n) { return 264 * (n / 3) + (n % 3 == 2 ? 8 : 0); }

// Decodes an LZF stream (the codec of PCD binary_compressed) into `out`, or only walks it when
// `out` is null: its decoded size in `out_size`, or false when it is corrupt (a token cut short,
// a back-reference before the start) or would exceed `limit` bytes. One walker for both, so the
// size check before allocating and the decoding cannot disagree.
bool LzfDecode(const unsigned char* in, std::size_t in_size, unsigned char* out, std::size_t limit,
               std::size_t* out_size) {
  std::size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (ip + len > in_size || len > limit - op) return false;
      if (out != nullptr) std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return false;
        len += in[ip++];
      }
      if (ip >= in_size) return false;
      const std::size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || len > limit - op) return false;
      if (out != nullptr) {
        for (std::size_t k = 0; k < len; ++k) out[op + k] = out[op + k - back];
      }
      op += len;
    }
  }
  *out_size = op;
  return true;
}

double ReadScalar(const unsigned char* p, const Field& f) {
  if (f.type == 'F') {
    if (f.size == 4) {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    double v;
    std::memcpy(&v, p, 8);
    return v;
  }
  return 0;  // x, y, z are always floating point (checked in the header)
}

// The points as read, in double; Finish() centres them (PointCloud::origin) and narrows them.
struct CloudBuilder {
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
  Eigen::Quaternionf viewpoint_orientation = Eigen::Quaternionf::Identity();

  PointCloud Finish() {
    PointCloud cloud;
    Eigen::Vector3d lo = points.empty() ? Eigen::Vector3d::Zero() : points[0];
    Eigen::Vector3d hi = lo;
    for (const Eigen::Vector3d& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    if (std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) > kCentreBeyond_m) {
      cloud.origin = (0.5 * (lo + hi)).array().round().matrix();
    }
    cloud.points.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      cloud.points[i] = (points[i] - cloud.origin).cast<float>();
    }
    points = {};
    cloud.viewpoint = (viewpoint - cloud.origin).cast<float>();
    cloud.viewpoint_orientation = viewpoint_orientation;
    return cloud;
  }
};

}  // namespace

std::vector<Eigen::Vector3f> PointsRelativeTo(const PointCloud& cloud,
                                              const Eigen::Vector3d& origin) {
  const Eigen::Vector3d shift = cloud.origin - origin;
  std::vector<Eigen::Vector3f> out(cloud.points.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = (cloud.points[i].cast<double>() + shift).cast<float>();
  }
  return out;
}

Result<PointCloud> ReadPcd(const std::string& path) {
  Result<std::string> file = io::ReadRegularFile(path, io::kMaxGeometryFileBytes, "point-cloud");
  if (!file.ok()) return file.status();
  const std::string& bytes = *file;
  std::vector<Field> fields;
  std::size_t width = 0, height = 1, points = 0;
  bool have_points = false, have_width = false;
  std::string data;
  CloudBuilder cloud;
  std::size_t pos = 0, line = 0;
  while (data.empty()) {
    if (pos >= bytes.size()) return Error(path, std::to_string(line), "header ends without DATA");
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string text = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream ls(text);
    std::string key;
    if (!(ls >> key) || key[0] == '#') continue;
    std::vector<std::string> v;
    for (std::string t; ls >> t;) v.push_back(t);
    const std::string where = std::to_string(line);
    auto number = [&](const std::string& t, std::size_t* out) {
      char* end = nullptr;
      const unsigned long long x = std::strtoull(t.c_str(), &end, 10);
      if (t.empty() || *end != '\0' || t[0] == '-') return false;
      *out = static_cast<std::size_t>(x);
      return true;
    };
    if (key == "VERSION") {
      continue;
    } else if (key == "FIELDS") {
      fields.clear();
      for (const std::string& name : v) fields.push_back({name});
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      if (v.size() != fields.size()) {
        return Error(path, where,
                     key + " has " + std::to_string(v.size()) + " entries for " +
                         std::to_string(fields.size()) + " fields");
      }
      for (std::size_t i = 0; i < v.size(); ++i) {
        std::size_t n = 0;
        if (key == "TYPE") {
          if (v[i] != "F" && v[i] != "I" && v[i] != "U")
            return Error(path, where, "unknown TYPE '" + v[i] + "'");
          fields[i].type = v[i][0];
        } else if (!number(v[i], &n) || n == 0 ||
                   (key == "SIZE" && n != 1 && n != 2 && n != 4 && n != 8) ||
                   (key == "COUNT" && n > (1u << 20))) {
          return Error(path, where, "bad " + key + " '" + v[i] + "'");
        } else if (key == "SIZE") {
          fields[i].size = static_cast<int>(n);
        } else {
          fields[i].count = static_cast<int>(n);
        }
      }
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      std::size_t n = 0;
      if (v.size() != 1 || !number(v[0], &n)) return Error(path, where, "bad " + key);
      if (key == "WIDTH") width = n, have_width = true;
      if (key == "HEIGHT") height = n;
      if (key == "POINTS") points = n, have_points = true;
    } else if (key == "VIEWPOINT") {
      if (v.size() != 7) return Error(path, where, "VIEWPOINT needs 7 numbers");
      double x[7];
      for (int i = 0; i < 7; ++i) {
        char* end = nullptr;
        x[i] = std::strtod(v[static_cast<std::size_t>(i)].c_str(), &end);
        if (*end != '\0' || !std::isfinite(x[i]) || std::fabs(x[i]) > 1e12) {
          return Error(path, where, "bad VIEWPOINT value");
        }
      }
      cloud.viewpoint = Eigen::Vector3d(x[0], x[1], x[2]);
      cloud.viewpoint_orientation = Eigen::Quaterniond(x[3], x[4], x[5], x[6]).cast<float>();
    } else if (key == "DATA") {
      if (v.size() != 1) return Error(path, where, "DATA needs one word");
      data = v[0];
      if (data != "ascii" && data != "binary" && data != "binary_compressed") {
        return Error(path, where, "unknown DATA '" + data + "'");
      }
    } else {
      return Error(path, where, "unknown header key '" + key + "'");
    }
  }
  if (!have_width) return Error(path, "header", "WIDTH missing");
  std::size_t area = 0;
  if (__builtin_mul_overflow(width, height, &area))
    return Error(path, "header", "WIDTH x HEIGHT overflows");
  if (!have_points) points = area;
  if (points != area) {
    return Error(path, "header",
                 "POINTS " + std::to_string(points) + " != WIDTH x HEIGHT " +
                     std::to_string(width * height));
  }
  if (points == 0) return Error(path, "header", "empty cloud (0 points)");
  int ix = -1, iy = -1, iz = -1;
  std::size_t record = 0, tokens = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    Field& f = fields[i];
    if (f.size == 0) return Error(path, "header", "SIZE missing for field '" + f.name + "'");
    f.offset = record;
    record +=
        static_cast<std::size_t>(f.size) * static_cast<std::size_t>(f.count);  // ≤ 8 · 2^20 each
    tokens += static_cast<std::size_t>(f.count);
    if (f.name == "x") ix = static_cast<int>(i);
    if (f.name == "y") iy = static_cast<int>(i);
    if (f.name == "z") iz = static_cast<int>(i);
  }
  if (ix < 0 || iy < 0 || iz < 0) return Error(path, "header", "fields x, y and z are required");
  for (int i : {ix, iy, iz}) {
    const Field& f = fields[static_cast<std::size_t>(i)];
    if (f.type != 'F' || (f.size != 4 && f.size != 8) || f.count != 1) {
      return Error(path, "header", "field '" + f.name + "' must be F 4 or F 8 with COUNT 1");
    }
  }
  const Field& fx = fields[static_cast<std::size_t>(ix)];
  const Field& fy = fields[static_cast<std::size_t>(iy)];
  const Field& fz = fields[static_cast<std::size_t>(iz)];
  // The data must be able to hold the points before any memory is set aside for them: an
  // ascii point needs at least two bytes per value, a binary one its record.
  // binary_compressed data can hold at most what LZF produces from the bytes present.
  const std::size_t remaining = bytes.size() - pos;
  const std::size_t min_bytes = data == "ascii" ? 2 * tokens : record;
  std::size_t data_bytes = 0;
  if (__builtin_mul_overflow(points, record, &data_bytes))
    return Error(path, "header", "data size overflows");
  if ((data != "binary_compressed" && points > remaining / std::max<std::size_t>(min_bytes, 1)) ||
      (data == "binary_compressed" &&
       data_bytes > LzfMaxOutput(remaining > 8 ? remaining - 8 : 0))) {
    return Error(path, "byte " + std::to_string(bytes.size()),
                 "truncated: " + std::to_string(points) + " points cannot fit in the " +
                     std::to_string(remaining) + " data bytes from byte " + std::to_string(pos));
  }
  auto check = [&](std::size_t i, const Eigen::Vector3d& p) -> Status {
    if (!p.allFinite()) {
      return Error(path, "point " + std::to_string(i), "is not finite (NaN or inf)");
    }
    return Status::Ok();
  };

  if (data != "binary_compressed") cloud.points.resize(points);  // the data can hold them
  if (data == "ascii") {
    // Token positions of x, y, z in a line.
    std::size_t tx = 0, ty = 0, tz = 0, t = 0;
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (static_cast<int>(i) == ix) tx = t;
      if (static_cast<int>(i) == iy) ty = t;
      if (static_cast<int>(i) == iz) tz = t;
      t += static_cast<std::size_t>(fields[i].count);
    }
    std::size_t i = 0;
    while (i < points) {
      if (pos >= bytes.size()) {
        return Error(
            path, std::to_string(line + 1),
            "truncated: " + std::to_string(i) + " of " + std::to_string(points) + " points");
      }
      std::size_t eol = bytes.find('\n', pos);
      if (eol == std::string::npos) eol = bytes.size();
      std::istringstream ls(bytes.substr(pos, eol - pos));
      pos = std::min(eol + 1, bytes.size());
      ++line;
      std::vector<std::string> tok;
      for (std::string s; ls >> s;) tok.push_back(s);
      if (tok.empty()) continue;
      if (tok.size() != tokens) {
        return Error(
            path, std::to_string(line),
            "expected " + std::to_string(tokens) + " values, found " + std::to_string(tok.size()));
      }
      double xyz[3];
      const std::size_t at[3] = {tx, ty, tz};
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        xyz[k] = std::strtod(tok[at[k]].c_str(), &end);
        if (*end != '\0') {
          return Error(path, std::to_string(line),
                       "'" + io::Abbreviate(tok[at[k]], 40) + "' is not a number");
        }
      }
      cloud.points[i] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
      GLOSSY_RETURN_IF_ERROR(check(i, cloud.points[i]));
      ++i;
    }
    return cloud.Finish();
  }

  const auto* raw = reinterpret_cast<const unsigned char*>(bytes.data());
  if (data == "binary") {
    if (remaining < data_bytes) {
      return Error(path, "byte " + std::to_string(bytes.size()),
                   "truncated: " + std::to_string(points * record) +
                       " data bytes expected from byte " + std::to_string(pos) + ", " +
                       std::to_string(bytes.size() - pos) + " present");
    }
    for (std::size_t i = 0; i < points; ++i) {
      const unsigned char* r = raw + pos + i * record;
      cloud.points[i] =
          Eigen::Vector3d(ReadScalar(r + fx.offset, fx), ReadScalar(r + fy.offset, fy),
                          ReadScalar(r + fz.offset, fz));
      GLOSSY_RETURN_IF_ERROR(check(i, cloud.points[i]));
    }
    return cloud.Finish();
  }

  // binary_compressed: two uint32 sizes, then LZF data laid out field by field.
  if (bytes.size() - pos < 8)
    return Error(path, "byte " + std::to_string(pos), "truncated compression header");
  std::uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, raw + pos, 4);
  std::memcpy(&uncompressed, raw + pos + 4, 4);
  if (uncompressed != data_bytes) {
    return Error(path, "byte " + std::to_string(pos + 4),
                 "uncompressed size " + std::to_string(uncompressed) +
                     " != " + std::to_string(points * record));
  }
  if (bytes.size() - pos - 8 < compressed) {
    return Error(path, "byte " + std::to_string(bytes.size()), "truncated compressed data");
  }
  if (uncompressed > LzfMaxOutput(compressed)) {
    return Error(path, "byte " + std::to_string(pos + 4),
                 "uncompressed size " + std::to_string(uncompressed) +
                     " impossible: LZF makes at most " + std::to_string(LzfMaxOutput(compressed)) +
                     " bytes of " + std::to_string(compressed));
  }
  // The stream must decode to exactly the declared size before that much memory is set aside.
  std::size_t decoded = 0;
  if (!LzfDecode(raw + pos + 8, compressed, nullptr, uncompressed, &decoded) ||
      decoded != uncompressed) {
    return Error(path, "byte " + std::to_string(pos + 8), "corrupt compressed data");
  }
  std::vector<unsigned char> plain(uncompressed);
  cloud.points.resize(points);
  if (!LzfDecode(raw + pos + 8, compressed, plain.data(), plain.size(), &decoded) ||
      decoded != plain.size()) {
    return Error(path, "byte " + std::to_string(pos + 8), "corrupt compressed data");
  }
  // Field-major layout: field f's values for all points start at points × offset(f).
  for (std::size_t i = 0; i < points; ++i) {
    auto at = [&](const Field& f) {
      return ReadScalar(plain.data() + points * f.offset + i * static_cast<std::size_t>(f.size), f);
    };
    cloud.points[i] = Eigen::Vector3d(at(fx), at(fy), at(fz));
    GLOSSY_RETURN_IF_ERROR(check(i, cloud.points[i]));
  }
  return cloud.Finish();
}

Result<PointCloud> ReadPly(const std::string& path) {
  Result<std::string> file = io::ReadRegularFile(path, io::kMaxGeometryFileBytes, "point-cloud");
  if (!file.ok()) return file.status();
  io::PlyReadOptions options;
  options.faces = false;
  Result<io::PlyData> ply = io::ParsePly(*file, path, options);
  if (!ply.ok()) return ply.status();
  if (ply->vertices.empty()) return Error(path, "header", "empty cloud (no vertices)");
  *file = std::string();
  CloudBuilder cloud;
  cloud.points.resize(ply->vertices.size());
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const auto& v = ply->vertices[i];
    cloud.points[i] = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  ply->vertices = {};
  return cloud.Finish();
}

Result<PointCloud> ReadPointCloud(const std::string& path) {
  auto ends_with = [&](const char* ext) {
    const std::size_t n = std::strlen(ext);
    if (path.size() < n) return false;
    for (std::size_t i = 0; i < n; ++i) {
      if (std::tolower(static_cast<unsigned char>(path[path.size() - n + i])) != ext[i])
        return false;
    }
    return true;
  };
  if (ends_with(".pcd")) return ReadPcd(path);
  if (ends_with(".ply")) return ReadPly(path);
  return Status::Error(ErrorCode::kInvalidArgument,
                       "%s: unknown point-cloud format (use .pcd or .ply)", path.c_str());
}

}  // namespace glossy::features
