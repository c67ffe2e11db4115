// SPDX-License-Identifier: MIT
#pragma once

#include <bit>
#include <cstdint>
#include <string_view>

namespace glossy {

/// 64-bit FNV-1a, fed bytes, little-endian words or doubles (by their bits). Used by the
/// configuration's hash and glossyd's checkpoint digest.
class Fnv1a {
 public:
  void AddBytes(std::string_view bytes) noexcept {
    for (const char ch : bytes) AddByte(static_cast<unsigned char>(ch));
  }
  void Add(std::uint64_t word) noexcept {
    for (int i = 0; i < 8; ++i) AddByte(static_cast<unsigned char>((word >> (8 * i)) & 0xFFU));
  }
  void Add(double v) noexcept { Add(std::bit_cast<std::uint64_t>(v)); }
  [[nodiscard]] std::uint64_t Value() const noexcept { return hash_; }

 private:
  void AddByte(unsigned char b) noexcept {
    hash_ ^= b;
    hash_ *= 0x100000001b3ULL;
  }
  std::uint64_t hash_ = 0xcbf29ce484222325ULL;
};

}  // namespace glossy
