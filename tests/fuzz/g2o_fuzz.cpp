// SPDX-License-Identifier: MIT
// libFuzzer target: a g2o pose-graph file. Every input is a graph or an error naming the line.
#include "fuzz_input.hpp"
#include "slam/g2o_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = glossy::fuzz::InputFile(data, size, ".g2o");
  const auto graph = glossy::slam::ReadG2o(path);
  if (!graph.ok() && graph.status().message().empty()) __builtin_trap();
  return 0;
}
