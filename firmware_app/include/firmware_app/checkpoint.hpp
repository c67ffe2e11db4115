// SPDX-License-Identifier: MIT
// glossyd's checkpoint (docs/runtime.md, "Checkpoints and resume"): after each submap, where the
// mission is (submaps done, samples taken, commands sent) and a digest of its state, in 64
// little-endian bytes with a CRC, written atomically next to the mission's configuration
// (config.json). The pipeline is a deterministic function of its samples, so `glossyd --resume
// DIR` rebuilds the state by flying the mission again from its start in lockstep (the simulator
// with the same commands, or the same log) and checks it against the digest when it reaches the
// checkpoint; it is not a memory image.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "alloc/fnv1a.hpp"
#include "alloc/status.hpp"

namespace glossy::firmware_app {

inline constexpr char kCheckpointMagic[8] = {'G', 'L', 'O', 'S', 'S', 'Y', 'C', 'K'};
inline constexpr std::uint32_t kCheckpointVersion = 1;
inline constexpr std::size_t kCheckpointBytes = 64;

/// One checkpoint.
struct Checkpoint {
  std::uint64_t config_hash = 0;  ///< config::ConfigHash of the mission's configuration.
  std::uint32_t backend = 0;      ///< config::HalBackend.
  std::uint32_t pace = 0;         ///< firmware_app::HalPace of the mission that wrote it.
  std::uint32_t submaps = 0;      ///< Submaps whose back end had run.
  std::uint64_t samples = 0;      ///< Samples the mission had taken by then.
  std::uint64_t digest = 0;       ///< StateDigest of the pipeline then.
  std::uint32_t commands = 0;     ///< Commands sent by then.
  std::uint32_t flags = 0;        ///< kCheckpointDropped.
};

/// Flag: the mission's queues had dropped samples by then (it cannot be flown again the same way).
inline constexpr std::uint32_t kCheckpointDropped = 1;

/// The checkpoint as its kCheckpointBytes bytes: magic (8), version, size, configuration hash
/// (8), backend, pace, submaps, commands, samples (8), digest (8), flags, CRC-32 of the rest.
[[nodiscard]] std::array<std::byte, kCheckpointBytes> EncodeCheckpoint(
    const Checkpoint& c) noexcept;
/// Decodes and checks (size, magic, version, CRC); the message says what is wrong.
[[nodiscard]] Result<Checkpoint> DecodeCheckpoint(std::span<const std::byte> bytes);
/// Reads `path` (a regular file) and decodes it; errors are prefixed with the path.
[[nodiscard]] Result<Checkpoint> ReadCheckpoint(const std::string& path);

/// The digest's building block: FNV-1a over 64-bit words and doubles' bits.
using Digest = Fnv1a;

}  // namespace glossy::firmware_app
