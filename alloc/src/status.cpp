// SPDX-License-Identifier: MIT
#include "alloc/status.hpp"

#include <cstdio>
#include <cstdlib>

namespace glossy {

std::string_view ErrorCodeName(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::kOk:
      return "ok";
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kOutOfRange:
      return "out_of_range";
    case ErrorCode::kOutOfMemory:
      return "out_of_memory";
    case ErrorCode::kCapacityExceeded:
      return "capacity_exceeded";
    case ErrorCode::kParseError:
      return "parse_error";
    case ErrorCode::kIoError:
      return "io_error";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kFailedPrecondition:
      return "failed_precondition";
    case ErrorCode::kDataLoss:
      return "data_loss";
    case ErrorCode::kTimeout:
      return "timeout";
    case ErrorCode::kUnavailable:
      return "unavailable";
  }
  return "unknown";
}

Status Status::Error(ErrorCode code, const char* format, ...) noexcept {
  GLOSSY_ASSERT(code != ErrorCode::kOk, "Status::Error needs an error code");
  Status s;
  s.code_ = code;
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(s.message_, sizeof(s.message_), format, args);
  va_end(args);
  if (n <= 0) {
    s.length_ = 0;
  } else if (static_cast<std::size_t>(n) > kMaxMessage) {
    // Mark the truncation so nobody mistakes a cut message for the whole one.
    s.message_[kMaxMessage - 3] = '.';
    s.message_[kMaxMessage - 2] = '.';
    s.message_[kMaxMessage - 1] = '.';
    s.length_ = static_cast<std::uint8_t>(kMaxMessage);
  } else {
    s.length_ = static_cast<std::uint8_t>(n);
  }
  return s;
}

namespace detail {

void AssertFail(const char* condition, const char* file, int line, const char* format,
                ...) noexcept {
  std::fprintf(stderr, "%s:%d: GLOSSY_ASSERT(%s) failed: ", file, line, condition);
  va_list args;
  va_start(args, format);
  std::vfprintf(stderr, format, args);
  va_end(args);
  std::fputc('\n', stderr);
  std::fflush(stderr);
  std::abort();
}

}  // namespace detail
}  // namespace glossy
