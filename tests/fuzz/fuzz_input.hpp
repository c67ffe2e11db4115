// SPDX-License-Identifier: MIT
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace glossy::fuzz {

/// Writes the fuzzer's input to a file of this process under /dev/shm (memory, not disk) with
/// the extension `ext` (readers choose the format by it) and returns its path: the readers are
/// fuzzed through the same file path an operator gives them.
inline std::string InputFile(const std::uint8_t* data, std::size_t size, const char* ext) {
  const std::string path = "/dev/shm/glossy_fuzz_" + std::to_string(::getpid()) + std::string(ext);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) __builtin_trap();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
  return path;
}

}  // namespace glossy::fuzz
