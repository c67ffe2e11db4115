// SPDX-License-Identifier: MIT
// libFuzzer target: a point cloud, PCD (ascii, binary, binary_compressed) or PLY as the first
// byte's low bit picks. A header may not promise more than the file can hold (issue 17).
#include "features/point_cloud_io.hpp"
#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char* ext = (data[0] & 1) != 0 ? ".ply" : ".pcd";
  const std::string path = glossy::fuzz::InputFile(data + 1, size - 1, ext);
  const auto cloud = glossy::features::ReadPointCloud(path);
  if (!cloud.ok() && cloud.status().message().empty()) __builtin_trap();
  return 0;
}
