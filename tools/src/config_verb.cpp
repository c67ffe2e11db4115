// SPDX-License-Identifier: MIT
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>

#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy config check|print|schema [--config FILE] [--set path=value]...\n"
    "  check  validate; print {\"ok\":true,\"hash\":...} or every error with its JSON path\n"
    "  print  print the effective configuration (defaults, FILE, then each --set)\n"
    "  schema list every field with its type and admissible values\n";

}  // namespace

int RunConfig(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? firmware_app::kExitUsage : firmware_app::kExitOk;
  }
  const std::string action = argv[1];
  if (action == "schema") {
    for (const config::FieldInfo& f : config::Schema()) {
      std::printf("%-40s %-9s %s\n", f.path.c_str(), f.type.c_str(), f.allowed.c_str());
    }
    return firmware_app::kExitOk;
  }
  if (action != "check" && action != "print") {
    std::fprintf(stderr, "glossy config: unknown action '%s'\n%s", action.c_str(), kUsage);
    return firmware_app::kExitUsage;
  }
  firmware_app::ConfigArgs args;
  for (int i = 2; i < argc; ++i) {
    std::string error;
    if (!args.Consume(argc, argv, i, error) || !error.empty()) {
      std::fprintf(stderr, "glossy config: %s\n%s",
                   error.empty() ? ("unknown argument '" + std::string(argv[i]) + "'").c_str()
                                 : error.c_str(),
                   kUsage);
      return firmware_app::kExitUsage;
    }
  }
  config::Config config;
  if (!firmware_app::LoadOrReport("glossy config", args, config)) {
    std::printf("{\"ok\":false}\n");
    return firmware_app::kExitFailure;
  }
  if (action == "print") {
    std::printf("%s\n", config::ToJsonString(config).c_str());
  } else {
    std::printf("{\"ok\":true,\"hash\":\"%016" PRIx64 "\"}\n", config::ConfigHash(config));
  }
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
