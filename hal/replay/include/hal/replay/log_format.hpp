// SPDX-License-Identifier: MIT
// The binary log of docs/log-format.md: a 32-byte header (magic, version, config hash, source),
// then records (type, length, stamp, payload, CRC-32), all little-endian.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <variant>

#include "alloc/status.hpp"
#include "hal/messages.hpp"
#include "hal/truth.hpp"

namespace glossy::hal::replay {

inline constexpr char kMagic[8] = {'G', 'L', 'O', 'S', 'S', 'Y', 'L', 'G'};
inline constexpr std::uint32_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 32;
inline constexpr std::size_t kRecordHeaderBytes =
    16;  ///< type u16, flags u16, length u32, stamp i64
inline constexpr std::size_t kRecordTrailerBytes = 4;  ///< CRC-32
inline constexpr std::size_t kMaxPayloadBytes = 4096;

/// Record types. Values below 32 are delivered by ReplayHal; 16–31 are commands; 32 and up are
/// ground truth for evaluation only.
enum class RecordType : std::uint16_t {
  kDvl = 1,
  kAttitude = 2,
  kDepth = 3,
  kSonar = 4,
  kStatus = 5,
  kTrajectory = 16,
  kTruePose = 32,
  kTrueScan = 33,
};

/// Lower-case name of a record type ("true_scan"), or "unknown".
const char* RecordTypeName(std::uint16_t type) noexcept;

/// Which backend wrote a log.
enum class LogSource : std::uint32_t { kUnknown = 0, kSim = 1, kDds = 2, kReplay = 3 };

/// The file header.
struct LogHeader {
  std::uint32_t version = kVersion;
  std::uint64_t config_hash = 0;
  LogSource source = LogSource::kUnknown;
};

/// Encodes the header into exactly kHeaderBytes.
void EncodeHeader(const LogHeader& h, std::span<std::byte, kHeaderBytes> out) noexcept;
/// Decodes and checks the header (magic, version, CRC); the message says what is wrong.
[[nodiscard]] Status DecodeHeader(std::span<const std::byte> in, LogHeader& h) noexcept;

/// Encodes a payload into `out` (at least kMaxPayloadBytes); returns its length.
std::size_t EncodeSample(const hal::SensorSample& s, std::byte* out, RecordType& type) noexcept;
std::size_t EncodeTrajectory(const hal::Trajectory& t, std::byte* out) noexcept;
std::size_t EncodeTruePose(const hal::TruePose& p, std::byte* out) noexcept;
std::size_t EncodeTrueScan(const hal::TrueScan& s, std::byte* out) noexcept;

/// A record's payload decoded: a sensor sample, a command, ground truth, or nothing (a type this
/// build does not know).
using RecordValue =
    std::variant<std::monostate, hal::SensorSample, hal::Trajectory, hal::TruePose, hal::TrueScan>;

/// Decodes the payload of a record of `type` with the Decode… function of its type; a type this
/// build does not know gives std::monostate. The one decoding every reader of a log goes
/// through (LogReader::Next calls it, so ReplayHal, glossy log and glossy map agree on what is
/// malformed); the message names the record type and what is wrong.
[[nodiscard]] Status DecodeRecord(std::uint16_t type, std::int64_t stamp_us,
                                  std::span<const std::byte> payload, RecordValue& out) noexcept;

/// Decodes a payload of the given type; fails when its length does not match its content (or a
/// boolean byte is not 0 or 1, or a count exceeds its maximum).
[[nodiscard]] Status DecodeSample(RecordType type, std::int64_t stamp_us,
                                  std::span<const std::byte> payload,
                                  hal::SensorSample& out) noexcept;
[[nodiscard]] Status DecodeTrajectory(std::int64_t stamp_us, std::span<const std::byte> payload,
                                      hal::Trajectory& out) noexcept;
[[nodiscard]] Status DecodeTruePose(std::int64_t stamp_us, std::span<const std::byte> payload,
                                    hal::TruePose& out) noexcept;
[[nodiscard]] Status DecodeTrueScan(std::int64_t stamp_us, std::span<const std::byte> payload,
                                    hal::TrueScan& out) noexcept;

}  // namespace glossy::hal::replay
