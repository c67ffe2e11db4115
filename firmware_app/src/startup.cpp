// SPDX-License-Identifier: MIT
#include "firmware_app/startup.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

#include "firmware_app/memory_layout.hpp"

namespace glossy::firmware_app {

bool ConfigArgs::Consume(int argc, char** argv, int& i, std::string& error) {
  const char* arg = argv[i];
  const bool is_config = std::strcmp(arg, "--config") == 0;
  const bool is_set = std::strcmp(arg, "--set") == 0;
  if (!is_config && !is_set) return false;
  if (i + 1 >= argc) {
    error = std::string(arg) + " needs a value";
    return true;
  }
  const char* value = argv[++i];
  if (is_config) {
    load.file = value;
  } else {
    load.overrides.emplace_back(value);
  }
  return true;
}

bool LoadOrReport(const char* program, const ConfigArgs& args, config::Config& out) {
  config::LoadResult result = config::LoadConfig(args.load);
  if (!result.ok()) {
    const std::string source = args.load.file.empty() ? "the configuration" : args.load.file;
    std::fprintf(stderr, "%s: %s is invalid (%zu error%s):\n", program, source.c_str(),
                 result.errors.size(), result.errors.size() == 1 ? "" : "s");
    std::fprintf(stderr, "%s\n", result.Message().c_str());
    return false;
  }
  out = *result.config;
  return true;
}

bool ReserveOrReport(const char* program, const config::Config& config, alloc::MemoryPlan& plan) {
  Status status = PlanMemory(config, plan);
  if (status.ok()) status = plan.Reserve(config.memory.budget_bytes, config.memory.prefault);
  if (!status.ok()) {
    std::fprintf(stderr, "%s: refusing to start: %s\n", program, status.c_str());
    return false;
  }
  return true;
}

std::size_t ResidentBytes() noexcept {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char text[128];
  const ssize_t n = ::read(fd, text, sizeof text - 1);
  ::close(fd);
  if (n <= 0) return 0;
  text[n] = '\0';
  // "size resident shared text lib data dt", in pages.
  unsigned long long size = 0, resident = 0;
  if (std::sscanf(text, "%llu %llu", &size, &resident) != 2) return 0;
  return static_cast<std::size_t>(resident) * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
}

}  // namespace glossy::firmware_app
