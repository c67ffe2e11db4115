// SPDX-License-Identifier: MIT
#include "features/point_cloud_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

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

// Decompresses LZF (the codec of PCD binary_compressed). False on corrupt input.
bool LzfDecompress(const unsigned char* in, std::size_t in_size, unsigned char* out,
                   std::size_t out_size) {
  std::size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (ip + len > in_size || op + len > out_size) return false;
      std::memcpy(out + op, in + ip, len);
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
      if (back > op || op + len > out_size) return false;
      for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
    }
  }
  return op == out_size;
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

}  // namespace

Result<PointCloud> ReadPcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(ErrorCode::kIoError, "%s: cannot open", path.c_str());
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<Field> fields;
  std::size_t width = 0, height = 1, points = 0;
  bool have_points = false, have_width = false;
  std::string data;
  PointCloud cloud;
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
        return Error(path, where, key + " has " + std::to_string(v.size()) + " entries for " +
                                      std::to_string(fields.size()) + " fields");
      }
      for (std::size_t i = 0; i < v.size(); ++i) {
        std::size_t n = 0;
        if (key == "TYPE") {
          if (v[i] != "F" && v[i] != "I" && v[i] != "U") return Error(path, where, "unknown TYPE '" + v[i] + "'");
          fields[i].type = v[i][0];
        } else if (!number(v[i], &n) || n == 0 || (key == "SIZE" && n != 1 && n != 2 && n != 4 && n != 8) ||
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
      float x[7];
      for (int i = 0; i < 7; ++i) {
        char* end = nullptr;
        x[i] = std::strtof(v[static_cast<std::size_t>(i)].c_str(), &end);
        if (*end != '\0' || !std::isfinite(x[i])) return Error(path, where, "bad VIEWPOINT value");
      }
      cloud.viewpoint = Eigen::Vector3f(x[0], x[1], x[2]);
      cloud.viewpoint_orientation = Eigen::Quaternionf(x[3], x[4], x[5], x[6]);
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
  if (__builtin_mul_overflow(width, height, &area)) return Error(path, "header", "WIDTH x HEIGHT overflows");
  if (!have_points) points = area;
  if (points != area) {
    return Error(path, "header", "POINTS " + std::to_string(points) + " != WIDTH x HEIGHT " +
                                      std::to_string(width * height));
  }
  if (points == 0) return Error(path, "header", "empty cloud (0 points)");
  int ix = -1, iy = -1, iz = -1;
  std::size_t record = 0, tokens = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    Field& f = fields[i];
    if (f.size == 0) return Error(path, "header", "SIZE missing for field '" + f.name + "'");
    f.offset = record;
    record += static_cast<std::size_t>(f.size) * static_cast<std::size_t>(f.count);  // ≤ 8 · 2^20 each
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
  const std::size_t remaining = bytes.size() - pos;
  const std::size_t min_bytes = data == "ascii" ? 2 * tokens : record;
  if ((data != "binary_compressed" && points > remaining / std::max<std::size_t>(min_bytes, 1)) ||
      (data == "binary_compressed" && points > (remaining + 1) * 200 / std::max<std::size_t>(record, 1))) {
    return Error(path, "byte " + std::to_string(bytes.size()),
                 "truncated: " + std::to_string(points) + " points cannot fit in the " +
                     std::to_string(remaining) + " data bytes from byte " + std::to_string(pos));
  }
  std::size_t data_bytes = 0;
  if (__builtin_mul_overflow(points, record, &data_bytes)) return Error(path, "header", "data size overflows");
  cloud.points.resize(points);
  auto check = [&](std::size_t i, const Eigen::Vector3f& p) -> Status {
    if (!p.allFinite()) {
      return Error(path, "point " + std::to_string(i), "is not finite (NaN or inf)");
    }
    return Status::Ok();
  };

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
        return Error(path, std::to_string(line + 1), "truncated: " + std::to_string(i) + " of " +
                                                         std::to_string(points) + " points");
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
        return Error(path, std::to_string(line), "expected " + std::to_string(tokens) +
                                                     " values, found " + std::to_string(tok.size()));
      }
      float xyz[3];
      const std::size_t at[3] = {tx, ty, tz};
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        xyz[k] = std::strtof(tok[at[k]].c_str(), &end);
        if (*end != '\0') return Error(path, std::to_string(line), "'" + tok[at[k]] + "' is not a number");
      }
      cloud.points[i] = Eigen::Vector3f(xyz[0], xyz[1], xyz[2]);
      GLOSSY_RETURN_IF_ERROR(check(i, cloud.points[i]));
      ++i;
    }
    return cloud;
  }

  const auto* raw = reinterpret_cast<const unsigned char*>(bytes.data());
  if (data == "binary") {
    if (remaining < data_bytes) {
      return Error(path, "byte " + std::to_string(bytes.size()),
                   "truncated: " + std::to_string(points * record) + " data bytes expected from byte " +
                       std::to_string(pos) + ", " + std::to_string(bytes.size() - pos) + " present");
    }
    for (std::size_t i = 0; i < points; ++i) {
      const unsigned char* r = raw + pos + i * record;
      cloud.points[i] = Eigen::Vector3f(static_cast<float>(ReadScalar(r + fx.offset, fx)),
                                        static_cast<float>(ReadScalar(r + fy.offset, fy)),
                                        static_cast<float>(ReadScalar(r + fz.offset, fz)));
      GLOSSY_RETURN_IF_ERROR(check(i, cloud.points[i]));
    }
    return cloud;
  }

  // binary_compressed: two uint32 sizes, then LZF data laid out field by field.
  if (bytes.size() - pos < 8) return Error(path, "byte " + std::to_string(pos), "truncated compression header");
  std::uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, raw + pos, 4);
  std::memcpy(&uncompressed, raw + pos + 4, 4);
  if (uncompressed != data_bytes) {
    return Error(path, "byte " + std::to_string(pos + 4), "uncompressed size " + std::to_string(uncompressed) +
                                                               " != " + std::to_string(points * record));
  }
  if (bytes.size() - pos - 8 < compressed) {
    return Error(path, "byte " + std::to_string(bytes.size()), "truncated compressed data");
  }
  // LZF expands at most ~132× (a 2-byte back-reference stands for ≤ 264 bytes).
  if (uncompressed / 200 > compressed + 1) {
    return Error(path, "byte " + std::to_string(pos), "uncompressed size impossible for the compressed size");
  }
  std::vector<unsigned char> plain(uncompressed);
  if (!LzfDecompress(raw + pos + 8, compressed, plain.data(), plain.size())) {
    return Error(path, "byte " + std::to_string(pos + 8), "corrupt compressed data");
  }
  // Field-major layout: field f's values for all points start at points × offset(f).
  for (std::size_t i = 0; i < points; ++i) {
    auto at = [&](const Field& f) {
      return static_cast<float>(ReadScalar(plain.data() + points * f.offset + i * static_cast<std::size_t>(f.size), f));
    };
    cloud.points[i] = Eigen::Vector3f(at(fx), at(fy), at(fz));
    GLOSSY_RETURN_IF_ERROR(check(i, cloud.points[i]));
  }
  return cloud;
}

namespace {

struct PlyProperty {
  std::string name;
  int size = 0;
  bool is_float = false;
  bool is_signed = false;
};

int PlyTypeSize(const std::string& t, bool* is_float, bool* is_signed) {
  *is_float = t == "float" || t == "float32" || t == "double" || t == "float64";
  *is_signed = *is_float || t == "char" || t == "int8" || t == "short" || t == "int16" ||
               t == "int" || t == "int32";
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

}  // namespace

Result<PointCloud> ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(ErrorCode::kIoError, "%s: cannot open", path.c_str());
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t pos = 0, line = 0;
  auto next_line = [&](std::string* out) {
    if (pos >= bytes.size()) return false;
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    *out = bytes.substr(pos, eol - pos);
    if (!out->empty() && out->back() == '\r') out->pop_back();
    pos = std::min(eol + 1, bytes.size());
    ++line;
    return true;
  };
  std::string text;
  if (!next_line(&text) || text != "ply") return Error(path, "1", "not a PLY file (no 'ply' line)");
  std::string format;
  std::size_t vertices = 0;
  bool in_vertex = false, vertex_seen = false, ended = false;
  std::vector<PlyProperty> props;
  while (next_line(&text)) {
    std::istringstream ls(text);
    std::string key;
    if (!(ls >> key) || key == "comment" || key == "obj_info") continue;
    const std::string where = std::to_string(line);
    if (key == "format") {
      std::string version;
      ls >> format >> version;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") {
        return Error(path, where, "unknown format '" + format + "'");
      }
    } else if (key == "element") {
      std::string name;
      long long count = -1;
      ls >> name >> count;
      if (count < 0) return Error(path, where, "bad element count");
      in_vertex = name == "vertex";
      if (!in_vertex && !vertex_seen && count > 0) {
        return Error(path, where, "element '" + name + "' before the vertex element (it must come first)");
      }
      if (in_vertex) {
        if (vertex_seen) return Error(path, where, "two vertex elements");
        vertex_seen = true;
        vertices = static_cast<std::size_t>(count);
      }
    } else if (key == "property") {
      if (!in_vertex) continue;  // later elements are not read
      std::string type, name;
      ls >> type;
      if (type == "list") return Error(path, where, "list properties in the vertex element are not supported");
      ls >> name;
      PlyProperty p;
      p.name = name;
      p.size = PlyTypeSize(type, &p.is_float, &p.is_signed);
      if (p.size == 0) return Error(path, where, "unknown property type '" + type + "'");
      props.push_back(p);
    } else if (key == "end_header") {
      ended = true;
      break;
    } else {
      return Error(path, where, "unknown header keyword '" + key + "'");
    }
  }
  if (!ended) return Error(path, std::to_string(line), "header ends without end_header");
  if (format.empty()) return Error(path, "header", "format missing");
  if (!vertex_seen || vertices == 0) return Error(path, "header", "empty cloud (no vertices)");
  int ix = -1, iy = -1, iz = -1;
  std::size_t record = 0;
  std::vector<std::size_t> offset;
  for (std::size_t i = 0; i < props.size(); ++i) {
    offset.push_back(record);
    record += static_cast<std::size_t>(props[i].size);
    if (props[i].name == "x") ix = static_cast<int>(i);
    if (props[i].name == "y") iy = static_cast<int>(i);
    if (props[i].name == "z") iz = static_cast<int>(i);
  }
  if (ix < 0 || iy < 0 || iz < 0) return Error(path, "header", "vertex properties x, y and z are required");
  for (int i : {ix, iy, iz}) {
    if (!props[static_cast<std::size_t>(i)].is_float) {
      return Error(path, "header", "vertex property '" + props[static_cast<std::size_t>(i)].name + "' must be float or double");
    }
  }
  const std::size_t remaining = bytes.size() - pos;
  std::size_t data_bytes = 0;
  if (__builtin_mul_overflow(vertices, record, &data_bytes) ||
      (format == "ascii" ? vertices > remaining / (2 * props.size()) : data_bytes > remaining)) {
    return Error(path, "byte " + std::to_string(bytes.size()),
                 "truncated: " + std::to_string(vertices) + " vertices cannot fit in the " +
                     std::to_string(remaining) + " data bytes from byte " + std::to_string(pos));
  }
  PointCloud cloud;
  cloud.points.resize(vertices);
  if (format == "ascii") {
    for (std::size_t v = 0; v < vertices; ++v) {
      if (!next_line(&text)) {
        return Error(path, std::to_string(line + 1), "truncated: " + std::to_string(v) + " of " +
                                                         std::to_string(vertices) + " vertices");
      }
      std::istringstream ls(text);
      std::vector<std::string> tok;
      for (std::string t; ls >> t;) tok.push_back(t);
      if (tok.size() < props.size()) {
        return Error(path, std::to_string(line), "expected " + std::to_string(props.size()) +
                                                     " values, found " + std::to_string(tok.size()));
      }
      float xyz[3];
      const int at[3] = {ix, iy, iz};
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        xyz[k] = std::strtof(tok[static_cast<std::size_t>(at[k])].c_str(), &end);
        if (*end != '\0') return Error(path, std::to_string(line), "'" + tok[static_cast<std::size_t>(at[k])] + "' is not a number");
      }
      cloud.points[v] = Eigen::Vector3f(xyz[0], xyz[1], xyz[2]);
      if (!cloud.points[v].allFinite()) return Error(path, "vertex " + std::to_string(v), "is not finite (NaN or inf)");
    }
    return cloud;
  }

  const bool swap = format == "binary_big_endian";
  auto read = [&](const unsigned char* p, const PlyProperty& prop) {
    unsigned char b[8];
    for (int k = 0; k < prop.size; ++k) b[k] = swap ? p[prop.size - 1 - k] : p[k];
    if (prop.size == 4) {
      float f;
      std::memcpy(&f, b, 4);
      return f;
    }
    double d;
    std::memcpy(&d, b, 8);
    return static_cast<float>(d);
  };
  const auto* raw = reinterpret_cast<const unsigned char*>(bytes.data()) + pos;
  for (std::size_t v = 0; v < vertices; ++v) {
    const unsigned char* r = raw + v * record;
    cloud.points[v] = Eigen::Vector3f(read(r + offset[static_cast<std::size_t>(ix)], props[static_cast<std::size_t>(ix)]),
                                      read(r + offset[static_cast<std::size_t>(iy)], props[static_cast<std::size_t>(iy)]),
                                      read(r + offset[static_cast<std::size_t>(iz)], props[static_cast<std::size_t>(iz)]));
    if (!cloud.points[v].allFinite()) return Error(path, "vertex " + std::to_string(v), "is not finite (NaN or inf)");
  }
  return cloud;
}

Result<PointCloud> ReadPointCloud(const std::string& path) {
  auto ends_with = [&](const char* ext) {
    const std::size_t n = std::strlen(ext);
    if (path.size() < n) return false;
    for (std::size_t i = 0; i < n; ++i) {
      if (std::tolower(static_cast<unsigned char>(path[path.size() - n + i])) != ext[i]) return false;
    }
    return true;
  };
  if (ends_with(".pcd")) return ReadPcd(path);
  if (ends_with(".ply")) return ReadPly(path);
  return Status::Error(ErrorCode::kInvalidArgument, "%s: unknown point-cloud format (use .pcd or .ply)",
                       path.c_str());
}

}  // namespace glossy::features
