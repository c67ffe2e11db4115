// SPDX-License-Identifier: MIT
#include "io/ply.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "io/file.hpp"

namespace glossy::io {
namespace {

enum class Type : std::uint8_t {
  kNone,
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

Type ParseType(std::string_view t) {
  if (t == "char" || t == "int8") return Type::kInt8;
  if (t == "uchar" || t == "uint8") return Type::kUint8;
  if (t == "short" || t == "int16") return Type::kInt16;
  if (t == "ushort" || t == "uint16") return Type::kUint16;
  if (t == "int" || t == "int32") return Type::kInt32;
  if (t == "uint" || t == "uint32") return Type::kUint32;
  if (t == "float" || t == "float32") return Type::kFloat32;
  if (t == "double" || t == "float64") return Type::kFloat64;
  return Type::kNone;
}

std::size_t SizeOf(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
    case Type::kNone:
      return 0;
  }
  return 0;
}

bool IsInteger(Type t) { return t != Type::kNone && t != Type::kFloat32 && t != Type::kFloat64; }

struct Property {
  std::string name;
  Type type = Type::kNone;        // the scalar's type, or a list's item type
  Type count_type = Type::kNone;  // a list's length type
  bool list = false;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::size_t line = 0;  // the header line that declares it
  std::vector<Property> props;
};

enum class Format : std::uint8_t { kAscii, kLittleEndian, kBigEndian };

// Message pieces appended one by one (no temporaries chained with +).
void Append(std::string& s, std::string_view v) { s.append(v); }
template <class T>
requires std::is_integral_v<T>
void Append(std::string& s, T v) { s.append(std::to_string(v)); }
template <class... A>
std::string Cat(const A&... a) {
  std::string s;
  (Append(s, a), ...);
  return s;
}

void Words(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

bool ParseUint64(std::string_view t, std::uint64_t* out) {
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), *out);
  return ec == std::errc() && end == t.data() + t.size();
}

bool ParseInt64(std::string_view t, std::int64_t* out) {
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), *out);
  return ec == std::errc() && end == t.data() + t.size();
}

bool ParseDouble(std::string_view t, double* out) {
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), *out);
  return ec == std::errc() && end == t.data() + t.size();
}

template <class T>
T Load(const unsigned char* p, bool swap) {
  unsigned char b[sizeof(T)];
  for (std::size_t k = 0; k < sizeof(T); ++k) b[k] = swap ? p[sizeof(T) - 1 - k] : p[k];
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// A binary value as double (exact for every integer type and float64).
double LoadDouble(const unsigned char* p, Type t, bool swap) {
  switch (t) {
    case Type::kInt8:
      return static_cast<signed char>(p[0]);
    case Type::kUint8:
      return p[0];
    case Type::kInt16:
      return Load<std::int16_t>(p, swap);
    case Type::kUint16:
      return Load<std::uint16_t>(p, swap);
    case Type::kInt32:
      return Load<std::int32_t>(p, swap);
    case Type::kUint32:
      return Load<std::uint32_t>(p, swap);
    case Type::kFloat32:
      return static_cast<double>(Load<float>(p, swap));
    case Type::kFloat64:
      return Load<double>(p, swap);
    case Type::kNone:
      break;
  }
  return 0;
}

// A binary integer (list lengths and indices, whose types the header check allows only as
// integers): every PLY integer type fits a double exactly.
std::int64_t LoadInt(const unsigned char* p, Type t, bool swap) {
  return static_cast<std::int64_t>(LoadDouble(p, t, swap));
}

class Parser {
 public:
  Parser(std::string_view bytes, const std::string& source, const PlyReadOptions& options)
      : bytes_(bytes), source_(source), options_(options) {}

  Result<PlyData> Run() {
    GLOSSY_RETURN_IF_ERROR(Header());
    GLOSSY_RETURN_IF_ERROR(CheckElements());
    GLOSSY_RETURN_IF_ERROR(CheckSizes());
    for (std::size_t e = 0; e < elements_.size() && static_cast<int>(e) <= last_needed_; ++e) {
      GLOSSY_RETURN_IF_ERROR(format_ == Format::kAscii ? AsciiElement(e) : BinaryElement(e));
    }
    return std::move(data_);
  }

 private:
  Status AtLine(std::size_t line, const std::string& what) const {
    return Status::Error(ErrorCode::kParseError, "%s:%zu: %s", source_.c_str(), line, what.c_str());
  }
  Status AtByte(std::size_t byte, const std::string& what) const {
    return Status::Error(ErrorCode::kParseError, "%s: byte %zu: %s", source_.c_str(), byte,
                         what.c_str());
  }

  bool NextLine(std::string_view* out) {
    if (pos_ >= bytes_.size()) return false;
    std::size_t eol = bytes_.find('\n', pos_);
    const std::size_t end = eol == std::string_view::npos ? bytes_.size() : eol;
    *out = bytes_.substr(pos_, end - pos_);
    if (!out->empty() && out->back() == '\r') out->remove_suffix(1);
    pos_ = eol == std::string_view::npos ? bytes_.size() : eol + 1;
    ++line_;
    return true;
  }

  Status Header() {
    std::string_view text;
    if (!NextLine(&text) || text != "ply") return AtLine(1, "not a PLY file (no 'ply' line)");
    bool have_format = false;
    for (;;) {
      if (!NextLine(&text)) return AtLine(line_, "header ends without end_header");
      Words(text, words_);
      if (words_.empty()) continue;
      const std::string_view key = words_[0];
      if (key == "comment" || key == "obj_info") continue;
      if (key == "end_header") break;
      if (key == "format") {
        if (have_format) return AtLine(line_, "second format line");
        if (words_.size() != 3 || words_[2] != "1.0") {
          return AtLine(line_, "format needs a name and version 1.0");
        }
        if (words_[1] == "ascii") {
          format_ = Format::kAscii;
        } else if (words_[1] == "binary_little_endian") {
          format_ = Format::kLittleEndian;
        } else if (words_[1] == "binary_big_endian") {
          format_ = Format::kBigEndian;
        } else {
          return AtLine(line_, Cat("unknown format '", Abbreviate(words_[1], 40), "'"));
        }
        have_format = true;
      } else if (key == "element") {
        Element e;
        if (words_.size() != 3 || !ParseUint64(words_[2], &e.count)) {
          return AtLine(line_, "element needs a name and a count (a non-negative integer)");
        }
        e.name = words_[1];
        e.line = line_;
        for (const Element& other : elements_) {
          if (other.name == e.name) {
            return AtLine(line_, Cat("element '", Abbreviate(e.name, 40), "' declared twice"));
          }
        }
        elements_.push_back(std::move(e));
      } else if (key == "property") {
        if (elements_.empty()) return AtLine(line_, "property before any element");
        Property p;
        if (words_.size() == 5 && words_[1] == "list") {
          p.list = true;
          p.count_type = ParseType(words_[2]);
          p.type = ParseType(words_[3]);
          if (!IsInteger(p.count_type)) {
            return AtLine(line_, Cat("list length type '", Abbreviate(words_[2], 40),
                                     "' is not an integer type"));
          }
          p.name = words_[4];
        } else if (words_.size() == 3) {
          p.type = ParseType(words_[1]);
          p.name = words_[2];
        } else {
          return AtLine(line_, "property needs a type and a name");
        }
        if (p.type == Type::kNone) {
          return AtLine(
              line_, Cat("unknown property type '", Abbreviate(words_[p.list ? 3 : 1], 40), "'"));
        }
        for (const Property& other : elements_.back().props) {
          if (other.name == p.name) {
            return AtLine(line_, Cat("property '", Abbreviate(p.name, 40), "' repeated"));
          }
        }
        elements_.back().props.push_back(std::move(p));
      } else {
        return AtLine(line_, Cat("unknown header keyword '", Abbreviate(key, 40), "'"));
      }
    }
    if (!have_format) return AtLine(line_, "header has no format line");
    data_start_ = pos_;
    return Status::Ok();
  }

  int Find(const Element& e, std::string_view name) const {
    for (std::size_t i = 0; i < e.props.size(); ++i) {
      if (e.props[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }

  Status CheckElements() {
    for (std::size_t i = 0; i < elements_.size(); ++i) {
      const Element& e = elements_[i];
      if (e.count > 0 && e.props.empty()) {
        return AtLine(e.line, Cat("element '", Abbreviate(e.name, 40), "' has ", e.count,
                                  " records but no properties"));
      }
      if (e.name == "vertex") {
        vertex_ = static_cast<int>(i);
        last_needed_ = static_cast<int>(i);
        if (e.count > kMaxPlyVertices) {
          return AtLine(e.line, Cat(e.count, " vertices exceed the limit of ", kMaxPlyVertices));
        }
        const char* names[6] = {"x", "y", "z", "nx", "ny", "nz"};
        for (int k = 0; k < 6; ++k) {
          slot_[k] = Find(e, names[k]);
          if (slot_[k] >= 0 && e.props[static_cast<std::size_t>(slot_[k])].list) {
            return AtLine(e.line, Cat("vertex property '", names[k], "' must not be a list"));
          }
        }
        if (slot_[0] < 0 || slot_[1] < 0 || slot_[2] < 0) {
          return AtLine(e.line, "vertex properties x, y and z are required");
        }
        const int normals = (slot_[3] >= 0) + (slot_[4] >= 0) + (slot_[5] >= 0);
        if (normals != 0 && normals != 3) {
          return AtLine(e.line, "vertex normals need all of nx, ny and nz");
        }
        has_normals_ = normals == 3;
      } else if (e.name == "face") {
        data_.has_face_element = true;
        if (!options_.faces) continue;
        face_ = static_cast<int>(i);
        last_needed_ = std::max(last_needed_, static_cast<int>(i));
        face_list_ = Find(e, "vertex_indices");
        if (face_list_ < 0) face_list_ = Find(e, "vertex_index");
        if (e.count > 0 && face_list_ < 0) {
          return AtLine(e.line, "face element needs a list property vertex_indices");
        }
        if (face_list_ >= 0) {
          const Property& p = e.props[static_cast<std::size_t>(face_list_)];
          if (!p.list || !IsInteger(p.type)) {
            return AtLine(e.line, "face vertex_indices must be a list of an integer type");
          }
        }
        // Every face gives at least one triangle.
        if (e.count > kMaxMeshTriangles) {
          return AtLine(
              e.line, Cat(e.count, " faces exceed the limit of ", kMaxMeshTriangles, " triangles"));
        }
      }
    }
    return Status::Ok();
  }

  // Every declared count against the bytes after the header, before anything is allocated:
  // binary records need at least their scalars and list lengths, ascii values 2 bytes each (a
  // digit and a separator; the file's last value may lack its separator).
  Status CheckSizes() const {
    const std::uint64_t remaining = bytes_.size() - data_start_;
    const std::uint64_t available = format_ == Format::kAscii ? remaining + 1 : remaining;
    std::uint64_t need = 0;
    for (const Element& e : elements_) {
      std::uint64_t record = 0;
      for (const Property& p : e.props) {
        record += format_ == Format::kAscii ? 2 : SizeOf(p.list ? p.count_type : p.type);
      }
      std::uint64_t bytes = 0;
      if (__builtin_mul_overflow(e.count, record, &bytes) ||
          __builtin_add_overflow(need, bytes, &need) || need > available) {
        const std::string what =
            Cat("truncated ", Abbreviate(e.name, 40), " list: ", e.count, " records of at least ",
                record, " bytes", " cannot fit in the ", remaining, " bytes after the header");
        return format_ == Format::kAscii ? AtLine(e.line, what) : AtByte(data_start_, what);
      }
    }
    return Status::Ok();
  }

  // The n − 2 triangles of the face `idx` (a fan from its first vertex).
  Status AddFace(std::uint64_t face, const std::int64_t* idx, std::size_t n, std::size_t line,
                 std::size_t byte) {
    const std::uint64_t vertex_count =
        vertex_ >= 0 ? elements_[static_cast<std::size_t>(vertex_)].count : 0;
    auto fail = [&](const std::string& what) {
      return format_ == Format::kAscii ? AtLine(line, what) : AtByte(byte, what);
    };
    for (std::size_t k = 0; k < n; ++k) {
      if (idx[k] < 0 || static_cast<std::uint64_t>(idx[k]) >= vertex_count) {
        return fail(Cat("face ", face, ": vertex index ", idx[k], " outside the ", vertex_count,
                        " vertices"));
      }
    }
    if (data_.triangles.size() + (n - 2) > kMaxMeshTriangles) {
      return fail(
          Cat("face ", face, ": the mesh exceeds the limit of ", kMaxMeshTriangles, " triangles"));
    }
    for (std::size_t k = 1; k + 1 < n; ++k) {
      data_.triangles.push_back({static_cast<std::uint32_t>(idx[0]),
                                 static_cast<std::uint32_t>(idx[k]),
                                 static_cast<std::uint32_t>(idx[k + 1])});
    }
    return Status::Ok();
  }

  Status FaceLength(std::uint64_t face, std::int64_t n, std::size_t line, std::size_t byte) const {
    if (n >= 3 && static_cast<std::uint64_t>(n) <= kMaxFaceVertices) return Status::Ok();
    const std::string what = Cat("face ", face, " has ", n, " vertices (",
                                 n < 3 ? "at least 3 needed" : "at most 64 allowed", ")");
    return format_ == Format::kAscii ? AtLine(line, what) : AtByte(byte, what);
  }

  void Reserve(std::size_t e) {
    const std::size_t count = static_cast<std::size_t>(elements_[e].count);  // bounded above
    if (static_cast<int>(e) == vertex_) {
      data_.vertices.reserve(count);
      if (has_normals_) data_.normals.reserve(count);
    } else if (static_cast<int>(e) == face_) {
      data_.triangles.reserve(count);
    }
  }

  Status StoreVertex(std::uint64_t index, const double* v, std::size_t line, std::size_t byte) {
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
      const std::string what = Cat("vertex ", index, " is not finite (NaN or inf)");
      return format_ == Format::kAscii ? AtLine(line, what) : AtByte(byte, what);
    }
    data_.vertices.push_back({v[0], v[1], v[2]});
    if (has_normals_) {
      data_.normals.push_back(
          {static_cast<float>(v[3]), static_cast<float>(v[4]), static_cast<float>(v[5])});
    }
    return Status::Ok();
  }

  Status BinaryElement(std::size_t ei) {
    const Element& e = elements_[ei];
    const bool is_vertex = static_cast<int>(ei) == vertex_, is_face = static_cast<int>(ei) == face_;
    const bool swap = (format_ == Format::kBigEndian) != (std::endian::native == std::endian::big);
    const auto* raw = reinterpret_cast<const unsigned char*>(bytes_.data());
    Reserve(ei);
    std::int64_t idx[kMaxFaceVertices];
    for (std::uint64_t r = 0; r < e.count; ++r) {
      const std::size_t record_start = pos_;
      double v[6] = {0, 0, 0, 0, 0, 0};
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        const std::size_t at = pos_;
        if (!p.list) {
          const std::size_t size = SizeOf(p.type);
          if (bytes_.size() - pos_ < size) return Truncated(e, r, at);
          if (is_vertex) {
            for (int s = 0; s < 6; ++s) {
              if (slot_[s] == static_cast<int>(k)) v[s] = LoadDouble(raw + pos_, p.type, swap);
            }
          }
          pos_ += size;
          continue;
        }
        const std::size_t count_size = SizeOf(p.count_type);
        if (bytes_.size() - pos_ < count_size) return Truncated(e, r, at);
        const std::int64_t n = LoadInt(raw + pos_, p.count_type, swap);
        pos_ += count_size;
        if (n < 0) return AtByte(at, Cat(e.name, " ", r, ": negative list length ", n));
        const std::size_t item = SizeOf(p.type);
        if (static_cast<std::uint64_t>(n) > (bytes_.size() - pos_) / item) {
          return Truncated(e, r, pos_);
        }
        if (is_face && static_cast<int>(k) == face_list_) {
          GLOSSY_RETURN_IF_ERROR(FaceLength(r, n, 0, at));
          for (std::int64_t i = 0; i < n; ++i) {
            idx[i] = LoadInt(raw + pos_, p.type, swap);
            pos_ += item;
          }
          GLOSSY_RETURN_IF_ERROR(AddFace(r, idx, static_cast<std::size_t>(n), 0, at));
        } else {
          pos_ += static_cast<std::size_t>(n) * item;
        }
      }
      if (is_vertex) GLOSSY_RETURN_IF_ERROR(StoreVertex(r, v, 0, record_start));
    }
    return Status::Ok();
  }

  Status Truncated(const Element& e, std::uint64_t record, std::size_t byte) const {
    const std::string what = Cat("truncated ", Abbreviate(e.name, 40), " list: ", e.name, " ",
                                 record, " of ", e.count, " ends early");
    return format_ == Format::kAscii ? AtLine(line_ + 1, what) : AtByte(byte, what);
  }

  Status AsciiElement(std::size_t ei) {
    const Element& e = elements_[ei];
    const bool is_vertex = static_cast<int>(ei) == vertex_, is_face = static_cast<int>(ei) == face_;
    Reserve(ei);
    std::int64_t idx[kMaxFaceVertices];
    std::string_view text;
    for (std::uint64_t r = 0; r < e.count; ++r) {
      do {
        if (!NextLine(&text)) return Truncated(e, r, 0);
        Words(text, words_);
      } while (words_.empty());
      std::size_t w = 0;
      double v[6] = {0, 0, 0, 0, 0, 0};
      auto too_few = [&]() {
        return AtLine(line_, Cat("too few values for ", Abbreviate(e.name, 40), " ", r, " (",
                                 words_.size(), " on the line)"));
      };
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (w >= words_.size()) return too_few();
        if (!p.list) {
          if (is_vertex) {
            for (int s = 0; s < 6; ++s) {
              if (slot_[s] != static_cast<int>(k)) continue;
              if (!ParseDouble(words_[w], &v[s])) {
                return AtLine(line_, Cat("'", Abbreviate(words_[w], 40), "' is not a number"));
              }
            }
          }
          ++w;
          continue;
        }
        std::int64_t n = 0;
        if (!ParseInt64(words_[w], &n) || n < 0) {
          return AtLine(line_, Cat("list length '", Abbreviate(words_[w], 40),
                                   "' is not a non-negative integer"));
        }
        ++w;
        const bool face_list = is_face && static_cast<int>(k) == face_list_;
        if (face_list) GLOSSY_RETURN_IF_ERROR(FaceLength(r, n, line_, 0));
        if (static_cast<std::uint64_t>(n) > words_.size() - w) return too_few();
        if (face_list) {
          for (std::int64_t i = 0; i < n; ++i, ++w) {
            if (!ParseInt64(words_[w], &idx[i])) {
              return AtLine(
                  line_, Cat("vertex index '", Abbreviate(words_[w], 40), "' is not an integer"));
            }
          }
          GLOSSY_RETURN_IF_ERROR(AddFace(r, idx, static_cast<std::size_t>(n), line_, 0));
        } else {
          w += static_cast<std::size_t>(n);
        }
      }
      if (w != words_.size()) {
        return AtLine(line_, Cat(words_.size() - w, " values more than the properties of ",
                                 Abbreviate(e.name, 40), " ", r));
      }
      if (is_vertex) GLOSSY_RETURN_IF_ERROR(StoreVertex(r, v, line_, 0));
    }
    return Status::Ok();
  }

  std::string_view bytes_;
  const std::string& source_;
  PlyReadOptions options_;
  Format format_ = Format::kAscii;
  std::size_t pos_ = 0, line_ = 0, data_start_ = 0;
  std::vector<Element> elements_;
  std::vector<std::string_view> words_;
  int vertex_ = -1, face_ = -1, face_list_ = -1;
  int slot_[6] = {-1, -1, -1, -1, -1, -1};  // property indices of x y z nx ny nz
  bool has_normals_ = false;
  int last_needed_ = -1;  // the last element read (those after it are not needed)
  PlyData data_;
};

}  // namespace

Result<PlyData> ParsePly(std::string_view bytes, const std::string& source,
                         const PlyReadOptions& options) {
  Parser parser(bytes, source, options);
  return parser.Run();
}

Result<PlyData> ReadPly(const std::string& path, std::string_view what,
                        const PlyReadOptions& options) {
  Result<std::string> bytes = ReadRegularFile(path, kMaxGeometryFileBytes, what);
  if (!bytes.ok()) return bytes.status();
  return ParsePly(*bytes, path, options);
}

}  // namespace glossy::io
