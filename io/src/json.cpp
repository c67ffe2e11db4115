// SPDX-License-Identifier: MIT
#include "io/json.hpp"

#include <string>
#include <vector>

#include "io/file.hpp"

namespace glossy::io {
namespace {

using json = nlohmann::json;

// The first byte at which arrays and objects nest deeper than kMaxJsonDepth, or npos. Strings
// are skipped (with their escapes), so brackets inside them do not count; the parser reports
// any other malformation.
std::size_t TooDeepAt(std::string_view text) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return std::string_view::npos;
}

// Builds the document as nlohmann's DOM parser does, refusing repeated keys, and keeps the path
// of the value being parsed for error messages.
class CheckedBuilder {
 public:
  explicit CheckedBuilder(json& root) : root_(root) {}

  bool null() { return Put(json(nullptr)); }
  bool boolean(bool v) { return Put(json(v)); }
  bool number_integer(json::number_integer_t v) { return Put(json(v)); }
  bool number_unsigned(json::number_unsigned_t v) { return Put(json(v)); }
  bool number_float(json::number_float_t v, const std::string&) { return Put(json(v)); }
  bool string(std::string& v) { return Put(json(std::move(v))); }
  bool binary(json::binary_t& v) { return Put(json(std::move(v))); }
  bool start_object(std::size_t) { return Open(json::object()); }
  bool start_array(std::size_t) { return Open(json::array()); }
  bool end_object() { return Close(); }
  bool end_array() { return Close(); }
  bool key(std::string& k) {
    Frame& f = stack_.back();
    if (f.node->contains(k)) {
      error_ = "duplicate key \"" + Abbreviate(k) + "\" in the object at " + Path(false);
      return false;
    }
    f.key = std::move(k);
    return true;
  }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& e) {
    error_position_ = position;
    std::string what = e.what();
    // nlohmann's text starts "[json.exception.parse_error.101] parse error at line 1, column 2: "
    // or "[json.exception.out_of_range.406] "; keep its description, our caller names the place.
    if (const std::size_t at = what.find("parse error"); at != std::string::npos) {
      const std::size_t colon = what.find(": ", at);
      if (colon != std::string::npos) what = what.substr(colon + 2);
    } else if (const std::size_t close = what.find("] "); close != std::string::npos) {
      what = what.substr(close + 2);
    }
    error_ = what;
    return false;
  }

  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] std::size_t error_position() const { return error_position_; }

 private:
  struct Frame {
    json* node;
    std::string key;  // the pending key of an object
  };

  json* Slot() {
    if (stack_.empty()) return &root_;
    Frame& f = stack_.back();
    if (f.node->is_array()) {
      f.node->push_back(json());
      return &f.node->back();
    }
    return &(*f.node)[f.key];
  }
  bool Put(json&& v) {
    *Slot() = std::move(v);
    return true;
  }
  bool Open(json&& v) {
    json* slot = Slot();
    *slot = std::move(v);
    stack_.push_back({slot, {}});
    return true;
  }
  bool Close() {
    stack_.pop_back();
    return true;
  }
  // ".a.b[3]" down to the innermost open container, and its pending key when `with_key`.
  std::string Path(bool with_key) const {
    std::string p;
    for (std::size_t i = 0; i < stack_.size(); ++i) {
      const Frame& f = stack_[i];
      const bool last = i + 1 == stack_.size();
      if (last && !with_key) break;
      // Appended piece by piece: GCC 12 warns (-Wrestrict, falsely) on "[" + to_string(..).
      if (f.node->is_array()) {
        p.push_back('[');
        p.append(std::to_string(f.node->size() - (last ? 0 : 1)));
        p.push_back(']');
      } else {
        p.push_back('.');
        p.append(Abbreviate(f.key));
      }
    }
    return p.empty() ? "(top level)" : p;
  }

  json& root_;
  std::vector<Frame> stack_;
  std::string error_;
  std::size_t error_position_ = std::string::npos;
};

}  // namespace

std::string LineColumn(std::string_view text, std::size_t offset) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return std::to_string(line) + ":" + std::to_string(column);
}

Result<nlohmann::json> ParseJson(std::string_view text, std::string_view source) {
  const std::string src(source);
  if (const std::size_t at = TooDeepAt(text); at != std::string_view::npos) {
    return Status::Error(ErrorCode::kParseError,
                         "%s:%s: JSON nested deeper than %d levels (arrays and objects)",
                         src.c_str(), LineColumn(text, at).c_str(), kMaxJsonDepth);
  }
  json root;
  CheckedBuilder builder(root);
  bool ok = false;
  try {
    ok = json::sax_parse(text.begin(), text.end(), &builder);
  } catch (const std::exception& e) {  // bad_alloc and anything nlohmann did not report
    return Status::Error(ErrorCode::kParseError, "%s: cannot parse JSON: %s", src.c_str(),
                         e.what());
  }
  if (ok) return root;
  if (builder.error_position() != std::string::npos) {
    // nlohmann counts the characters read, one past the offending one.
    const std::size_t at = builder.error_position() > 0 ? builder.error_position() - 1 : 0;
    return Status::Error(ErrorCode::kParseError, "%s:%s: invalid JSON: %s", src.c_str(),
                         LineColumn(text, at).c_str(), builder.error().c_str());
  }
  return Status::Error(ErrorCode::kParseError, "%s: %s", src.c_str(), builder.error().c_str());
}

}  // namespace glossy::io
