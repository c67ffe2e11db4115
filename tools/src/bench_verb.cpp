// SPDX-License-Identifier: MIT
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "tools/verbs.hpp"

namespace glossy::tools {

int RunBench(int argc, char** argv) {
  // argv[0] is "bench"; an optional first word selects a suite by name prefix.
  std::vector<std::string> args = {"glossy bench"};
  int i = 1;
  if (i < argc && argv[i][0] != '-') {
    args.push_back(std::string("--benchmark_filter=^") + argv[i] + "/");
    ++i;
  }
  for (; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0) {
      std::puts(
          "usage: glossy bench [SUITE] [--benchmark_* options]\n"
          "  SUITE: alloc, posegraph, features, hal, maps, planner (benchmarks are named "
          "SUITE/...)");
      return firmware_app::kExitOk;
    }
    args.emplace_back(argv[i]);
  }
  std::vector<char*> c_args;
  for (std::string& a : args) c_args.push_back(a.data());
  int c_argc = static_cast<int>(c_args.size());
  benchmark::Initialize(&c_argc, c_args.data());
  if (benchmark::ReportUnrecognizedArguments(c_argc, c_args.data()))
    return firmware_app::kExitUsage;
  const std::size_t ran = benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (ran == 0) {
    std::fprintf(stderr, "glossy bench: no benchmark matched\n");
    return firmware_app::kExitUsage;
  }
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
