// SPDX-License-Identifier: MIT
// glossyd: the onboard active-SLAM module. It loads the configuration, reserves its memory
// plan, and either flies a simulated mission in lockstep (--hal sim --out DIR) or prints the
// plan and exits.
#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "alloc/allocation_counter.hpp"
#include "alloc/memory_plan.hpp"
#include "config/config.hpp"
#include "firmware_app/checkpoint.hpp"
#include "firmware_app/mission_run.hpp"
#include "firmware_app/number_option.hpp"
#include "firmware_app/startup.hpp"

namespace {

constexpr const char* kUsage =
    "usage: glossyd [--hal sim | replay LOG | dds] [--world FILE] [--seed N] [--method M]\n"
    "               [--submaps N] [--out DIR] [--record LOG]\n"
    "               [--lockstep | --realtime | --time-scale F]\n"
    "               [--linger S] [--single-thread] [--config FILE]\n"
    "               [--set path=value]... [--print-config] [--quiet] [--help]\n"
    "       glossyd --resume DIR [--quiet] [--linger S] [--single-thread]\n"
    "\n"
    "Starts Glossy on the embedded default configuration, overridden by FILE and by each\n"
    "--set (for example --set memory.budget_bytes=1000000), and reserves its memory plan.\n"
    "With --out DIR it flies a simulated mission in lockstep (the simulator steps only when the\n"
    "pipeline asks for the next sample, so the mission is a function of configuration, world and\n"
    "seed) and writes its outputs in DIR (docs/mission-outputs.md); without it, it prints the\n"
    "memory plan and exits.\n"
    "  --hal sim       the simulator backend (hal.backend; the default)\n"
    "  --hal replay LOG  replay a log recorded with --record (hal.replay_file): the mission is\n"
    "                  flown again from its samples and every command is compared with the log's\n"
    "                  (replay.json); give it the recording's configuration options\n"
    "  --hal dds       the vehicle over Cyclone DDS (hal.dds_config_file, loopback only): a\n"
    "                  separate process such as 'glossy sim --dds' (docs/runtime.md)\n"
    "  --record LOG    write every sample received, command sent and ground truth to LOG\n"
    "  --world FILE    hal.world_file (default config/worlds/tank.json)\n"
    "  --seed N        hal.seed\n"
    "  --method M      policy.method: ours, no_revisit, random_revisit or dead_reckoning\n"
    "  --submaps N     mission.submaps: end after N submaps (default 25)\n"
    "  --lockstep      the simulator or log steps only when the mission asks for a sample, and\n"
    "                  the front end waits for each back end: bit-for-bit reproducible (the\n"
    "                  default for sim and replay; not with dds)\n"
    "  --realtime      pace the simulator at wall-clock speed, as a vehicle delivers data\n"
    "  --time-scale F  pace it at F times wall-clock speed (0.001 <= F <= 1000); with --hal dds,\n"
    "                  how fast the vehicle runs (for the back end's deadline)\n"
    "  --linger S      keep the status server up S seconds after the mission (0 <= S <= 86400)\n"
    "  --resume DIR    fly a killed mission of DIR again from its config.json, in lockstep, check\n"
    "                  it against DIR/checkpoint.bin when it gets there, and go on to its end\n"
    "                  (lockstep simulator missions and replays; docs/runtime.md)\n"
    "  --single-thread drive the backend from the mission thread (the reference for the HAL\n"
    "                  thread, which otherwise runs it: docs/runtime.md)\n"
    "  --quiet         no progress line per submap\n"
    "  --print-config  print the effective configuration as JSON and exit\n"
    "While a mission flies, the status server (web.*, default http://127.0.0.1:8080/) shows it\n"
    "(docs/status-api.md); --set web.enabled=false turns it off, --set web.port=0 picks a\n"
    "free port (printed).\n"
    "The mission ends after N submaps, when exploration is complete, or on SIGINT/SIGTERM, and\n"
    "writes its outputs in every case. A progress line per submap goes to stderr, one JSON\n"
    "summary line to stdout.\n";

volatile std::sig_atomic_t g_stop = 0;

extern "C" void OnSignal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  using namespace glossy;
  // stdio allocates a stream's buffer with malloc on its first output; give stdout a static one
  // so that output after the memory plan is sealed allocates nothing (the malloc-level counter
  // saw exactly that one allocation).
  static char stdout_buffer[BUFSIZ];
  std::setvbuf(stdout, stdout_buffer, _IOLBF, sizeof stdout_buffer);

  firmware_app::ConfigArgs config_args;
  bool print_config = false, quiet = false, single_thread = false, lockstep = false;
  std::string out_dir, record_log, resume_dir;
  bool mission_option = false;  // anything --resume cannot be combined with
  double time_scale = 0, linger_s = 0;
  // Mission options are configuration values: they enter the configuration (and its hash) as
  // --set overrides after every --config and --set of the command line.
  std::vector<std::string> mission_sets;
  for (int i = 1; i < argc; ++i) {
    std::string error;
    const std::string a = argv[i];
    if (config_args.Consume(argc, argv, i, error)) {
      mission_option = true;
      if (!error.empty()) {
        std::fprintf(stderr, "glossyd: %s\n%s", error.c_str(), kUsage);
        return firmware_app::kExitUsage;
      }
    } else if (a == "--print-config") {
      print_config = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--single-thread") {
      single_thread = true;
    } else if (a == "--realtime") {
      time_scale = 1.0;
      mission_option = true;
    } else if (a == "--lockstep") {
      lockstep = true;
      mission_option = true;
    } else if (a == "--resume") {
      if (i + 1 >= argc || argv[i + 1][0] == '\0') {
        std::fprintf(stderr, "glossyd: --resume needs the mission's directory\n%s", kUsage);
        return firmware_app::kExitUsage;
      }
      resume_dir = argv[++i];
    } else if (a == "--time-scale" || a == "--linger") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "glossyd: %s needs a value\n%s", a.c_str(), kUsage);
        return firmware_app::kExitUsage;
      }
      const bool scale = a == "--time-scale";
      const Result<double> v =
          scale ? firmware_app::ParseOption(a, argv[++i],
                                            firmware_app::OptionRange<double>{0.001, 1000})
                : firmware_app::ParseOption(a, argv[++i],
                                            firmware_app::OptionRange<double>{0, 86400}, "seconds");
      if (!v.ok()) {
        std::fprintf(stderr, "glossyd: %s\n%s", v.status().c_str(), kUsage);
        return firmware_app::kExitUsage;
      }
      (scale ? time_scale : linger_s) = *v;
      if (scale) mission_option = true;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    } else if (a == "--hal" || a == "--world" || a == "--seed" || a == "--method" ||
               a == "--submaps" || a == "--out" || a == "--record") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "glossyd: %s needs a value\n%s", a.c_str(), kUsage);
        return firmware_app::kExitUsage;
      }
      const std::string v = argv[++i];
      mission_option = true;
      if (a == "--hal") {
        mission_sets.push_back("hal.backend=\"" + v + "\"");
        if (v == "replay") {
          if (i + 1 >= argc || std::string(argv[i + 1]).rfind("--", 0) == 0) {
            std::fprintf(stderr, "glossyd: --hal replay needs the log to replay\n%s", kUsage);
            return firmware_app::kExitUsage;
          }
          mission_sets.push_back("hal.replay_file=\"" + std::string(argv[++i]) + "\"");
        }
      } else if (a == "--record") {
        record_log = v;
      } else if (a == "--out") {
        out_dir = v;
      } else if (a == "--world") {
        mission_sets.push_back("hal.world_file=\"" + v + "\"");
      } else if (a == "--seed") {
        mission_sets.push_back("hal.seed=" + v);
      } else if (a == "--method") {
        mission_sets.push_back("policy.method=\"" + v + "\"");
      } else {
        mission_sets.push_back("mission.submaps=" + v);
      }
    } else {
      std::fprintf(stderr, "glossyd: unknown argument '%s'\n%s", argv[i], kUsage);
      return firmware_app::kExitUsage;
    }
  }
  std::optional<firmware_app::Checkpoint> checkpoint;
  if (!resume_dir.empty()) {
    // The mission's own configuration and where it had got to; nothing else may change it.
    if (mission_option || print_config) {
      std::fprintf(stderr,
                   "glossyd: --resume takes the mission from DIR (its config.json): only --quiet, "
                   "--linger and --single-thread go with it\n%s",
                   kUsage);
      return firmware_app::kExitUsage;
    }
    Result<firmware_app::Checkpoint> k = firmware_app::ReadCheckpoint(
        (std::filesystem::path(resume_dir) / "checkpoint.bin").string());
    if (!k.ok()) {
      std::fprintf(stderr, "glossyd: --resume: %s\n", k.status().c_str());
      return firmware_app::kExitFailure;
    }
    checkpoint = *k;
    config_args.load.file = (std::filesystem::path(resume_dir) / "config.json").string();
    out_dir = resume_dir;
  }
  if (lockstep && time_scale > 0) {
    std::fprintf(stderr,
                 "glossyd: --lockstep steps the mission by its samples; --realtime and "
                 "--time-scale pace it by the clock: give one of them\n%s",
                 kUsage);
    return firmware_app::kExitUsage;
  }
  if (!record_log.empty() && out_dir.empty()) {
    std::fprintf(stderr, "glossyd: --record needs a mission (--out DIR)\n%s", kUsage);
    return firmware_app::kExitUsage;
  }
  for (std::string& s : mission_sets) config_args.load.overrides.push_back(std::move(s));
  config::Config config;
  if (!firmware_app::LoadOrReport("glossyd", config_args, config))
    return firmware_app::kExitFailure;
  if (print_config) {
    std::printf("%s\n", config::ToJsonString(config).c_str());
    return firmware_app::kExitOk;
  }
  if (lockstep && config.hal.backend == config::HalBackend::kDds) {
    std::fprintf(stderr,
                 "glossyd: --lockstep: the vehicle over DDS (hal.backend dds) delivers at its own "
                 "pace and cannot be stepped\n");
    return firmware_app::kExitUsage;
  }
  alloc::MemoryPlan plan;
  const std::size_t rss_before_plan = firmware_app::ResidentBytes();
  if (!firmware_app::ReserveOrReport("glossyd", config, plan)) return firmware_app::kExitFailure;
  const std::uint64_t hash = config::ConfigHash(config);
  if (!out_dir.empty()) {
    // The first SIGINT or SIGTERM ends the mission (outputs are written); the handler then
    // resets, so a second one ends the process at once.
    struct sigaction action {};
    action.sa_handler = OnSignal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
    std::fprintf(stderr, "glossyd: configuration %016" PRIx64 ", %s, %s in %s, seed %llu, %s\n",
                 hash, std::string(config::HalBackendName(config.hal.backend)).c_str(),
                 std::string(config::PolicyMethodName(config.policy.method)).c_str(),
                 config.hal.world_file.c_str(), static_cast<unsigned long long>(config.hal.seed),
                 plan.FormatTable().c_str());
    firmware_app::MissionRunOptions options;
    options.rss_before_plan_bytes = rss_before_plan;
    options.out_dir = out_dir;
    options.progress = !quiet;
    options.time_scale = time_scale;
    options.linger_s = linger_s;
    options.record_log = record_log;
    options.threads = !single_thread;
    options.resume = checkpoint;
    if (checkpoint) {
      std::fprintf(stderr,
                   "glossyd: resuming %s: flying its mission again to submap %u (%llu samples), "
                   "then on\n",
                   out_dir.c_str(), checkpoint->submaps,
                   static_cast<unsigned long long>(checkpoint->samples));
    }
    // A replay at the recorded speed (hal.replay_speed) is paced at 1x unless told otherwise.
    if (config.hal.backend == config::HalBackend::kReplay &&
        config.hal.replay_speed == config::ReplaySpeed::kRecorded && time_scale == 0 &&
        !checkpoint && !lockstep) {
      options.time_scale = 1.0;
    }
    return firmware_app::RunMission(config, plan, options, g_stop);
  }
  // Start-up ends here: the report is composed first, since composing it allocates.
  const std::string report = plan.FormatTable();
  const std::string budget = alloc::FormatBytes(config.memory.budget_bytes);
  plan.Seal();
  std::fprintf(stderr, "glossyd: configuration %016" PRIx64 ", memory plan reserved and sealed\n",
               hash);
  std::printf("memory plan (budget %llu bytes = %s):\n%s",
              static_cast<unsigned long long>(config.memory.budget_bytes), budget.c_str(),
              report.c_str());
  std::fflush(stdout);
  std::fprintf(stderr,
               "glossyd: no --out DIR: not flying a mission; exiting (heap allocations after "
               "seal: %" PRIu64 ")\n",
               alloc::PostSealAllocations());
  return firmware_app::kExitOk;
}
