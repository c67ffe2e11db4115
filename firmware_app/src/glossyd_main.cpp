// SPDX-License-Identifier: MIT
// glossyd: the onboard active-SLAM module. It loads the configuration, reserves its memory
// plan, and (until the mission pipeline lands) prints the plan and exits.
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>

#include "alloc/allocation_counter.hpp"
#include "alloc/memory_plan.hpp"
#include "config/config.hpp"
#include "firmware_app/startup.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"

namespace {

constexpr const char* kUsage =
    "usage: glossyd [--config FILE] [--set path=value]... [--print-config] [--help]\n"
    "\n"
    "Starts Glossy on the embedded default configuration, overridden by FILE and by each\n"
    "--set (for example --set memory.budget_bytes=1000000). Prints the memory plan.\n"
    "  --print-config  print the effective configuration as JSON and exit\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace glossy;
  // stdio allocates a stream's buffer with malloc on its first output; give stdout a static one
  // so that output after the memory plan is sealed allocates nothing (the malloc-level counter
  // saw exactly that one allocation).
  static char stdout_buffer[BUFSIZ];
  std::setvbuf(stdout, stdout_buffer, _IOLBF, sizeof stdout_buffer);
  firmware_app::ConfigArgs config_args;
  bool print_config = false;
  for (int i = 1; i < argc; ++i) {
    std::string error;
    if (config_args.Consume(argc, argv, i, error)) {
      if (!error.empty()) {
        std::fprintf(stderr, "glossyd: %s\n%s", error.c_str(), kUsage);
        return firmware_app::kExitUsage;
      }
    } else if (std::strcmp(argv[i], "--print-config") == 0) {
      print_config = true;
    } else if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    } else {
      std::fprintf(stderr, "glossyd: unknown argument '%s'\n%s", argv[i], kUsage);
      return firmware_app::kExitUsage;
    }
  }

  config::Config config;
  if (!firmware_app::LoadOrReport("glossyd", config_args, config))
    return firmware_app::kExitFailure;
  if (print_config) {
    std::printf("%s\n", config::ToJsonString(config).c_str());
    return firmware_app::kExitOk;
  }

  alloc::MemoryPlan plan;
  if (!firmware_app::ReserveOrReport("glossyd", config, plan)) return firmware_app::kExitFailure;
  // Components that exist take their storage from the plan now, so a plan that is too small
  // for them fails here, at start, and the report shows what they use.
  slam::PoseGraph graph;
  slam::PoseGraphSolver solver;
  Status s = graph.Init(*plan.Get("slam.graph"), config.capacities.max_submaps,
                        config.capacities.max_factors);
  if (s.ok()) {
    s = solver.Init(*plan.Get("slam.solver"),
                    {config.capacities.max_submaps, config.capacities.max_factors,
                     config.capacities.max_factor_blocks});
  }
  if (!s.ok()) {
    std::fprintf(stderr, "glossyd: refusing to start: pose graph: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  // Start-up ends here: the report is composed first, since composing it allocates.
  const std::string report = plan.FormatTable();
  const std::string budget = alloc::FormatBytes(config.memory.budget_bytes);
  const std::uint64_t hash = config::ConfigHash(config);
  plan.Seal();

  std::fprintf(stderr, "glossyd: configuration %016" PRIx64 ", memory plan reserved and sealed\n",
               hash);
  std::printf("memory plan (budget %llu bytes = %s):\n%s",
              static_cast<unsigned long long>(config.memory.budget_bytes), budget.c_str(),
              report.c_str());
  std::fflush(stdout);
  std::fprintf(stderr,
               "glossyd: the mission pipeline is not in this build; exiting "
               "(heap allocations after seal: %" PRIu64 ")\n",
               alloc::PostSealAllocations());
  return firmware_app::kExitOk;
}
