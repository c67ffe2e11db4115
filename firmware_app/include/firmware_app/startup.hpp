// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "alloc/memory_plan.hpp"
#include "config/config.hpp"

namespace glossy::firmware_app {

/// Exit codes shared by glossyd and every `glossy` verb.
enum ExitCode : int { kExitOk = 0, kExitFailure = 1, kExitUsage = 2 };

/// The configuration options every program takes: `--config FILE` and repeated
/// `--set path=value`; Consume recognises them one at a time.
struct ConfigArgs {
  config::LoadOptions load;

  /// If argv[i] is a configuration option, takes it (and its value, advancing i) and returns
  /// true; a missing value is reported in `error`.
  bool Consume(int argc, char** argv, int& i, std::string& error);
};

/// Loads the configuration; on failure prints every error to stderr, prefixed by `program`.
[[nodiscard]] bool LoadOrReport(const char* program, const ConfigArgs& args, config::Config& out);

/// Plans and reserves glossyd's memory for `config`; on failure prints why to stderr.
[[nodiscard]] bool ReserveOrReport(const char* program, const config::Config& config,
                                   alloc::MemoryPlan& plan);

/// The process's resident memory in bytes now (Linux /proc/self/statm; 0 when unreadable).
/// Allocates nothing (a read into a stack buffer), so the back end can sample it per submap.
[[nodiscard]] std::size_t ResidentBytes() noexcept;

}  // namespace glossy::firmware_app
