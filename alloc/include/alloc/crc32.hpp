// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace glossy {

/// CRC-32 (IEEE 802.3, reflected, as zlib's crc32) of `bytes`, continuing from `crc` (0 to
/// start). Used by the log and vocabulary file formats.
std::uint32_t Crc32(std::span<const std::byte> bytes, std::uint32_t crc = 0) noexcept;

}  // namespace glossy
