// SPDX-License-Identifier: MIT
// glossy: the command-line tools. Each verb prints one JSON summary line on stdout and human
// messages on stderr; exit 0 on success, 1 on a runtime failure, 2 on a usage error.
#include <cstdio>
#include <cstring>
#include <new>
#include <string>

#include "tools/verbs.hpp"

namespace {

struct Verb {
  const char* name;
  int (*run)(int argc, char** argv);
  const char* summary;
};

constexpr Verb kVerbs[] = {
    {"config", glossy::tools::RunConfig, "check or print a configuration"},
    {"posegraph", glossy::tools::RunPosegraph, "optimise a g2o pose graph, or print a marginal"},
    {"features", glossy::tools::RunFeatures, "normals, Harris3D keypoints and SHOT352 of a cloud"},
    {"vocab", glossy::tools::RunVocab, "build or inspect a bag-of-words vocabulary"},
    {"icp", glossy::tools::RunIcp, "align two point clouds (point-to-point or point-to-plane)"},
    {"sim", glossy::tools::RunSim,
     "simulate the HAUV along a survey (record a log, or run on DDS)"},
    {"log", glossy::tools::RunLog, "summarise a recorded log or export it as CSV"},
    {"map", glossy::tools::RunMap, "build submap maps and the global map from a log (.bt, .ply)"},
    {"eval", glossy::tools::RunEval,
     "fly every (world, method, seed) mission; Table I, results.csv and figures"},
    {"bench", glossy::tools::RunBench, "run the Google Benchmark suites"},
};

void PrintUsage(std::FILE* out) {
  std::fputs("usage: glossy <verb> [options]   (glossy <verb> --help for each)\n\nverbs:\n", out);
  for (const Verb& v : kVerbs) std::fprintf(out, "  %-10s %s\n", v.name, v.summary);
}

}  // namespace

namespace glossy::tools {

int UsageError(const char* verb, const std::string& message, const char* usage) {
  std::fprintf(stderr, "glossy %s: %s\n%s", verb, message.c_str(), usage);
  return firmware_app::kExitUsage;
}

}  // namespace glossy::tools

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintUsage(stderr);
    return glossy::firmware_app::kExitUsage;
  }
  if (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    PrintUsage(stdout);
    return glossy::firmware_app::kExitOk;
  }
  for (const Verb& v : kVerbs) {
    if (std::strcmp(argv[1], v.name) != 0) continue;
    try {
      return v.run(argc - 1, argv + 1);
    } catch (const std::bad_alloc&) {
      std::fprintf(stderr, "glossy %s: out of memory\n", v.name);
      return glossy::firmware_app::kExitFailure;
    }
  }
  std::fprintf(stderr, "glossy: unknown verb '%s'\n", argv[1]);
  PrintUsage(stderr);
  return glossy::firmware_app::kExitUsage;
}
