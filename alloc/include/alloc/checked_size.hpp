// SPDX-License-Identifier: MIT
// Sizes computed from a configuration with overflow detection: a CheckedSize is a std::size_t
// that becomes kSizeOverflow, and stays it, when a sum or product does not fit in 64 bits, so
// that a memory plan reports "overflows" instead of a size wrapped modulo 2^64.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace glossy::alloc {

/// The value of a size that does not fit in std::size_t (no real size is this large: the
/// memory plan refuses it as an overflow).
inline constexpr std::size_t kSizeOverflow = SIZE_MAX;

/// A byte or item count whose arithmetic saturates at kSizeOverflow (sticky: any operation with
/// an overflowed operand overflows).
class CheckedSize {
 public:
  /// The exact value `v` (kSizeOverflow means overflowed).
  constexpr CheckedSize(std::size_t v = 0) noexcept
      : v_(v) {}  // NOLINT(google-explicit-constructor)
  /// The overflowed size.
  static constexpr CheckedSize Overflow() noexcept { return CheckedSize(kSizeOverflow); }
  /// The count of a non-negative double (already rounded by the caller); overflow when it is not
  /// finite, negative or not below 2^64.
  static CheckedSize FromDouble(double v) noexcept {
    if (!(v >= 0.0 && v < 18446744073709551616.0)) return Overflow();
    return CheckedSize(static_cast<std::size_t>(v));
  }

  /// The value, kSizeOverflow when it overflowed.
  [[nodiscard]] constexpr std::size_t value() const noexcept { return v_; }
  /// True when a step did not fit.
  [[nodiscard]] constexpr bool overflowed() const noexcept { return v_ == kSizeOverflow; }

  friend constexpr CheckedSize operator+(CheckedSize a, CheckedSize b) noexcept {
    std::size_t r = 0;
    if (a.overflowed() || b.overflowed() || __builtin_add_overflow(a.v_, b.v_, &r))
      return Overflow();
    return CheckedSize(r);
  }
  friend constexpr CheckedSize operator*(CheckedSize a, CheckedSize b) noexcept {
    std::size_t r = 0;
    if (a.overflowed() || b.overflowed() || __builtin_mul_overflow(a.v_, b.v_, &r))
      return Overflow();
    return CheckedSize(r);
  }
  /// a − b, or 0 when b > a (counts never go negative); overflow stays overflow.
  friend constexpr CheckedSize operator-(CheckedSize a, CheckedSize b) noexcept {
    if (a.overflowed() || b.overflowed()) return Overflow();
    return CheckedSize(a.v_ >= b.v_ ? a.v_ - b.v_ : 0);
  }
  constexpr CheckedSize& operator+=(CheckedSize b) noexcept { return *this = *this + b; }
  constexpr CheckedSize& operator*=(CheckedSize b) noexcept { return *this = *this * b; }
  /// Rounded up to a multiple of `a` (> 0).
  [[nodiscard]] constexpr CheckedSize RoundUp(std::size_t a) const noexcept {
    const CheckedSize n = *this + CheckedSize(a - 1);
    return n.overflowed() ? Overflow() : CheckedSize(n.v_ / a * a);
  }

 private:
  std::size_t v_;
};

}  // namespace glossy::alloc
