// SPDX-License-Identifier: MIT
// libFuzzer target: a world file (JSON). Every input is a world or a located error.
#include <string>

#include "hal/sim/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  glossy::hal::sim::World world;
  // Mesh files are looked up in a directory that does not exist: only the JSON is fuzzed here.
  const glossy::Status s = glossy::hal::sim::ParseWorld(text, "fuzz.json", "/nonexistent", world);
  if (!s.ok() && s.message().empty()) __builtin_trap();
  return 0;
}
