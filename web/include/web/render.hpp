// SPDX-License-Identifier: MIT
// The status server's responses, rendered into fixed buffers (no heap): /api/status,
// /api/history and /api/map as JSON (docs/status-api.schema.json) and /metrics in the
// Prometheus text exposition format (version 0.0.4). Pure functions of the published values,
// so they are tested without a network.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "status/history.hpp"
#include "status/snapshot.hpp"

namespace glossy::web {

/// Text into caller-owned storage. When something does not fit, the buffer keeps what fitted
/// and ok() turns false for good (the caller answers 500, never a cut response).
class TextBuffer {
 public:
  explicit TextBuffer(std::span<char> storage) noexcept : storage_(storage) {}
  void Append(std::string_view s) noexcept;
  void Append(char c) noexcept;
  /// printf-style; a result that does not fit sets !ok().
  void Appendf(const char* format, ...) noexcept __attribute__((format(printf, 2, 3)));
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  [[nodiscard]] std::string_view view() const noexcept { return {storage_.data(), size_}; }
  [[nodiscard]] std::size_t capacity() const noexcept { return storage_.size(); }
  /// Marks the text as unusable (a writer found it malformed).
  void Fail() noexcept { ok_ = false; }
  void Clear() noexcept {
    size_ = 0;
    ok_ = true;
  }

 private:
  std::span<char> storage_;
  std::size_t size_ = 0;
  bool ok_ = true;
};

/// A JSON writer that places separators itself. Strings are escaped (RFC 8259); numbers that
/// are not finite are written as null. Nesting deeper than kMaxDepth sets the buffer's !ok().
class JsonWriter {
 public:
  static constexpr int kMaxDepth = 16;
  explicit JsonWriter(TextBuffer& out) noexcept : out_(out) {}
  void BeginObject() noexcept { Open('{'); }
  void EndObject() noexcept { Close('}'); }
  void BeginArray() noexcept { Open('['); }
  void EndArray() noexcept { Close(']'); }
  /// The key of the next value (inside an object).
  void Key(std::string_view key) noexcept;
  void String(std::string_view s) noexcept;
  void Number(double v) noexcept;
  void Uint(std::uint64_t v) noexcept;
  void Int(std::int64_t v) noexcept;
  void Bool(bool v) noexcept;
  void Null() noexcept;
  /// A key and its value (inside an object).
  void String(std::string_view key, std::string_view s) noexcept {
    Key(key);
    String(s);
  }
  void Number(std::string_view key, double v) noexcept {
    Key(key);
    Number(v);
  }
  void Uint(std::string_view key, std::uint64_t v) noexcept {
    Key(key);
    Uint(v);
  }
  void Int(std::string_view key, std::int64_t v) noexcept {
    Key(key);
    Int(v);
  }
  void Bool(std::string_view key, bool v) noexcept {
    Key(key);
    Bool(v);
  }

 private:
  void Separate() noexcept;
  void Open(char c) noexcept;
  void Close(char c) noexcept;
  TextBuffer& out_;
  std::array<bool, kMaxDepth> first_{};
  int depth_ = 0;
  bool after_key_ = false;
};

/// The status server's own counters, shown beside the mission's.
struct ServerCounters {
  std::uint32_t threads = 0;
  std::uint64_t requests = 0;          ///< Requests answered (any status).
  std::uint64_t errors = 0;            ///< Answered with 4xx or 5xx.
  std::uint64_t not_ready = 0;         ///< 503: nothing published yet, or no worker buffer.
  std::uint64_t too_large = 0;         ///< 413: a body, or request headers over the limit.
  std::uint64_t log_messages = 0;      ///< Civetweb's error-log lines (counted, not printed).
  std::uint64_t heap_allocations = 0;  ///< By the worker threads (Civetweb's per request).
  bool low_priority = true;            ///< Its threads run at the lowest priority.
};

/// /api/status ($defs/status).
void RenderStatus(const status::Snapshot& s, const ServerCounters& server, JsonWriter& w) noexcept;
/// /api/history ($defs/history).
void RenderHistory(const status::History& h, JsonWriter& w) noexcept;
/// /api/map ($defs/map).
void RenderTopView(const status::TopView& v, JsonWriter& w) noexcept;
/// /metrics: the numeric figures of /api/status (not the decision's candidates, the last loop
/// closure or Σ_r's elements) with # HELP and # TYPE, units in the names, counters in _total.
void RenderMetrics(const status::Snapshot& s, const ServerCounters& server,
                   TextBuffer& out) noexcept;

/// Bytes a worker needs for the largest response (the history of kMaxSubmaps submaps or the
/// largest top view, whichever is longer).
[[nodiscard]] std::size_t MaxResponseBytes() noexcept;

}  // namespace glossy::web
