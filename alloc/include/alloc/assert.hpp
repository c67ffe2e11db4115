// SPDX-License-Identifier: MIT
#pragma once

namespace glossy::detail {

/// Prints the failed condition, its location and the formatted values, then aborts.
[[noreturn]] void AssertFail(const char* condition, const char* file, int line, const char* format,
                             ...) noexcept __attribute__((format(printf, 4, 5)));

}  // namespace glossy::detail

/// Checks a programming invariant (never an input error); on failure prints the values and aborts.
/// Usage: GLOSSY_ASSERT(i < n, "i=%zu n=%zu", i, n);
#define GLOSSY_ASSERT(cond, ...)                                            \
  do {                                                                      \
    if (__builtin_expect(!(cond), 0)) {                                     \
      ::glossy::detail::AssertFail(#cond, __FILE__, __LINE__, __VA_ARGS__); \
    }                                                                       \
  } while (false)
