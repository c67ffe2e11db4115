// SPDX-License-Identifier: MIT
#include "firmware_app/checkpoint.hpp"

#include <bit>
#include <cstring>

#include "alloc/crc32.hpp"
#include "io/file.hpp"

namespace glossy::firmware_app {
namespace {

template <class T>
void Put(std::array<std::byte, kCheckpointBytes>& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);  // little-endian hosts only (static_assert below)
}

template <class T>
T Get(std::span<const std::byte> b, std::size_t at) {
  T v{};
  std::memcpy(&v, b.data() + at, sizeof v);
  return v;
}

static_assert(std::endian::native == std::endian::little, "checkpoints are little-endian");

}  // namespace

std::array<std::byte, kCheckpointBytes> EncodeCheckpoint(const Checkpoint& c) noexcept {
  std::array<std::byte, kCheckpointBytes> b{};
  std::memcpy(b.data(), kCheckpointMagic, sizeof kCheckpointMagic);
  Put<std::uint32_t>(b, 8, kCheckpointVersion);
  Put<std::uint32_t>(b, 12, static_cast<std::uint32_t>(kCheckpointBytes));
  Put<std::uint64_t>(b, 16, c.config_hash);
  Put<std::uint32_t>(b, 24, c.backend);
  Put<std::uint32_t>(b, 28, c.pace);
  Put<std::uint32_t>(b, 32, c.submaps);
  Put<std::uint32_t>(b, 36, c.commands);
  Put<std::uint64_t>(b, 40, c.samples);
  Put<std::uint64_t>(b, 48, c.digest);
  Put<std::uint32_t>(b, 56, c.flags);
  Put<std::uint32_t>(b, 60, Crc32(std::span<const std::byte>(b.data(), 60)));
  return b;
}

Result<Checkpoint> DecodeCheckpoint(std::span<const std::byte> b) {
  if (b.size() != kCheckpointBytes) {
    return Status::Error(ErrorCode::kDataLoss,
                         "%zu bytes, a checkpoint has %zu (truncated or not one)", b.size(),
                         kCheckpointBytes);
  }
  if (std::memcmp(b.data(), kCheckpointMagic, sizeof kCheckpointMagic) != 0) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "not a glossyd checkpoint (no GLOSSYCK magic)");
  }
  const auto version = Get<std::uint32_t>(b, 8);
  if (version != kCheckpointVersion) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "checkpoint version %u, this build reads version %u", version,
                         kCheckpointVersion);
  }
  if (Get<std::uint32_t>(b, 12) != kCheckpointBytes ||
      (Get<std::uint32_t>(b, 56) & ~kCheckpointDropped) != 0) {
    return Status::Error(ErrorCode::kDataLoss, "checkpoint header is malformed");
  }
  const auto crc = Get<std::uint32_t>(b, 60);
  if (crc != Crc32(b.first(60))) {
    return Status::Error(ErrorCode::kDataLoss, "checkpoint CRC mismatch (corrupt)");
  }
  Checkpoint c;
  c.config_hash = Get<std::uint64_t>(b, 16);
  c.backend = Get<std::uint32_t>(b, 24);
  c.pace = Get<std::uint32_t>(b, 28);
  c.submaps = Get<std::uint32_t>(b, 32);
  c.commands = Get<std::uint32_t>(b, 36);
  c.samples = Get<std::uint64_t>(b, 40);
  c.digest = Get<std::uint64_t>(b, 48);
  c.flags = Get<std::uint32_t>(b, 56);
  return c;
}

Result<Checkpoint> ReadCheckpoint(const std::string& path) {
  Result<std::string> text = io::ReadRegularFile(path, 4096, "checkpoint");
  if (!text.ok()) return text.status();
  Result<Checkpoint> c = DecodeCheckpoint(
      std::span<const std::byte>(reinterpret_cast<const std::byte*>(text->data()), text->size()));
  if (!c.ok()) return Status::Error(c.status().code(), "%s: %s", path.c_str(), c.status().c_str());
  return c;
}

}  // namespace glossy::firmware_app
