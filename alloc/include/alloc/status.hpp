// SPDX-License-Identifier: MIT
#pragma once

#include <cstdarg>
#include <cstddef>
#include <cstdint>
#include <new>
#include <string_view>
#include <type_traits>
#include <utility>

#include "alloc/assert.hpp"

namespace glossy {

/// The kind of an expected failure; the message says which input and where.
enum class ErrorCode : std::uint8_t {
  kOk = 0,
  kInvalidArgument,
  kOutOfRange,
  kOutOfMemory,
  kCapacityExceeded,
  kParseError,
  kIoError,
  kNotFound,
  kFailedPrecondition,
  kDataLoss,
  kTimeout,
  kUnavailable,
};

/// Returns the lower-case name of `code` ("out_of_memory").
std::string_view ErrorCodeName(ErrorCode code) noexcept;

/// An expected failure as a value: a code and a message held inline, so that creating or copying
/// one never touches the heap (usable on the per-scan path). Long messages are truncated.
class [[nodiscard]] Status {
 public:
  static constexpr std::size_t kMaxMessage = 200;

  /// Creates the success value.
  constexpr Status() noexcept = default;
  /// Copies only the meaningful part of the message.
  Status(const Status& other) noexcept { *this = other; }
  Status& operator=(const Status& other) noexcept {
    code_ = other.code_;
    length_ = other.length_;
    for (std::size_t i = 0; i < length_; ++i) message_[i] = other.message_[i];
    message_[length_] = '\0';
    return *this;
  }

  /// Returns the success value.
  static constexpr Status Ok() noexcept { return Status(); }

  /// Creates an error with a printf-style message; `code` must not be kOk.
  static Status Error(ErrorCode code, const char* format, ...) noexcept
      __attribute__((format(printf, 2, 3)));

  /// True when this is the success value.
  [[nodiscard]] constexpr bool ok() const noexcept { return code_ == ErrorCode::kOk; }
  /// The error code (kOk on success).
  [[nodiscard]] constexpr ErrorCode code() const noexcept { return code_; }
  /// The message ("" on success).
  [[nodiscard]] std::string_view message() const noexcept {
    return length_ == 0 ? std::string_view() : std::string_view(message_, length_);
  }
  /// The message as a NUL-terminated string ("" on success).
  [[nodiscard]] const char* c_str() const noexcept { return length_ == 0 ? "" : message_; }

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::uint8_t length_ = 0;
  // Only the first length_ bytes (and a NUL) are meaningful and ever copied; the rest is left
  // uninitialised so that the success value costs two stores, not a 200-byte clear.
  char message_[kMaxMessage + 1];
};

/// Either a value of T or an error Status; never both. Holds the value inline (no heap).
template <class T>
class [[nodiscard]] Result {
 public:
  /// Creates a result holding `value`.
  Result(T value) noexcept(
      std::is_nothrow_move_constructible_v<T>)  // NOLINT(google-explicit-constructor)
      : has_value_(true) {
    new (&storage_) T(std::move(value));
  }
  /// Creates a failed result; `status` must be an error.
  Result(Status status) noexcept : status_(status) {  // NOLINT(google-explicit-constructor)
    GLOSSY_ASSERT(!status_.ok(), "a Result built from a Status needs an error status");
  }
  Result(const Result& other) : status_(other.status_), has_value_(other.has_value_) {
    if (has_value_) new (&storage_) T(*other.ptr());
  }
  Result(Result&& other) noexcept(std::is_nothrow_move_constructible_v<T>)
      : status_(other.status_), has_value_(other.has_value_) {
    if (has_value_) new (&storage_) T(std::move(*other.ptr()));
  }
  Result& operator=(const Result& other) {
    if (this != &other) {
      Result copy(other);  // may throw; *this is untouched if it does
      *this = std::move(copy);
    }
    return *this;
  }
  Result& operator=(Result&& other) noexcept {
    static_assert(std::is_nothrow_move_constructible_v<T>,
                  "Result assignment needs a non-throwing move");
    if (this != &other) {
      this->~Result();
      new (this) Result(std::move(other));
    }
    return *this;
  }
  ~Result() {
    if (has_value_) ptr()->~T();
  }

  /// True when a value is held.
  [[nodiscard]] bool ok() const noexcept { return has_value_; }
  /// The error (Status::Ok() when a value is held).
  [[nodiscard]] const Status& status() const noexcept { return status_; }
  /// The value; must be ok().
  [[nodiscard]] T& value() & noexcept {
    GLOSSY_ASSERT(has_value_, "value() of a failed Result: %s", status_.c_str());
    return *ptr();
  }
  [[nodiscard]] const T& value() const& noexcept {
    GLOSSY_ASSERT(has_value_, "value() of a failed Result: %s", status_.c_str());
    return *ptr();
  }
  [[nodiscard]] T&& value() && noexcept {
    GLOSSY_ASSERT(has_value_, "value() of a failed Result: %s", status_.c_str());
    return std::move(*ptr());
  }
  T* operator->() noexcept { return &value(); }
  const T* operator->() const noexcept { return &value(); }
  T& operator*() & noexcept { return value(); }
  const T& operator*() const& noexcept { return value(); }

 private:
  T* ptr() noexcept { return std::launder(reinterpret_cast<T*>(&storage_)); }
  const T* ptr() const noexcept { return std::launder(reinterpret_cast<const T*>(&storage_)); }

  Status status_;
  bool has_value_ = false;
  alignas(T) unsigned char storage_[sizeof(T)];
};

}  // namespace glossy

/// Returns from the enclosing function when `expr` (a Status) is an error.
#define GLOSSY_RETURN_IF_ERROR(expr)                 \
  do {                                               \
    ::glossy::Status glossy_status_ = (expr);        \
    if (!glossy_status_.ok()) return glossy_status_; \
  } while (false)
