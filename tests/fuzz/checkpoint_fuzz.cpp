// SPDX-License-Identifier: MIT
// libFuzzer target: a checkpoint file (glossyd --resume). Every input is a checkpoint or an error
// naming the file and what is wrong; a decoded one encodes back to the same bytes.
#include <cstring>

#include "firmware_app/checkpoint.hpp"
#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = glossy::fuzz::InputFile(data, size, ".bin");
  const auto read = glossy::firmware_app::ReadCheckpoint(path);
  if (!read.ok() && std::strstr(read.status().c_str(), path.c_str()) == nullptr) __builtin_trap();
  const auto decoded = glossy::firmware_app::DecodeCheckpoint(
      std::span<const std::byte>(reinterpret_cast<const std::byte*>(data), size));
  if (decoded.ok() != read.ok()) __builtin_trap();
  if (decoded.ok()) {
    const auto again = glossy::firmware_app::EncodeCheckpoint(*decoded);
    if (size != again.size() || std::memcmp(again.data(), data, size) != 0) __builtin_trap();
  }
  return 0;
}
