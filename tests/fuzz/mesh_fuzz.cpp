// SPDX-License-Identifier: MIT
// libFuzzer target: a world mesh, PLY (ascii or binary) or OBJ as the first byte's low bit picks.
// Declared counts, face sizes and triangle counts must be bounded before anything is allocated
// (a 20 MB file once took 2.3 GB: issue 17).
#include <vector>

#include "fuzz_input.hpp"
#include "hal/sim/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char* ext = (data[0] & 1) != 0 ? ".obj" : ".ply";
  const std::string path = glossy::fuzz::InputFile(data + 1, size - 1, ext);
  std::vector<glossy::hal::sim::Vec3> corners;
  const glossy::Status s = glossy::hal::sim::ReadMesh(path, corners);
  if (!s.ok() && s.message().empty()) __builtin_trap();
  return 0;
}
