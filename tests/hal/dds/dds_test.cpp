// SPDX-License-Identifier: MIT
// DdsHal against `glossy sim --dds` as a separate vehicle process, on the loopback-only DDS
// configuration, inside a private network namespace (scripts/netns_run.sh).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>
#include <thread>
#include <vector>

#include "../hal_contract.hpp"
#include "hal/dds/dds_hal.hpp"
#include "mapping/from_config.hpp"
#include "planning/from_config.hpp"
#include "sim_support.hpp"
#include "temp_path.hpp"

extern char** environ;

namespace glossy::testing {
namespace {

const std::string kLoopback = std::string(GLOSSY_SOURCE_DIR) + "/config/dds/loopback.xml";

// A `glossy sim --dds` child process, ended by its PID.
class Vehicle {
 public:
  Vehicle(const std::string& tag, std::vector<std::string> extra) {
    out_ = TempPath("vehicle_" + tag + ".json").string();
    std::vector<std::string> args = {GLOSSY_TOOL,
                                     "sim",
                                     "--dds",
                                     "--set",
                                     "hal.dds_config_file=\"" + kLoopback + "\"",
                                     "--world",
                                     std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, GLOSSY_TOOL, &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    EXPECT_EQ(rc, 0) << "cannot start " << GLOSSY_TOOL;
    if (rc != 0) pid_ = -1;
  }
  ~Vehicle() { Stop(SIGTERM); }
  Vehicle(const Vehicle&) = delete;
  Vehicle& operator=(const Vehicle&) = delete;

  // Sends `sig` and reaps the process (SIGKILL after 10 s).
  int Stop(int sig) {
    if (pid_ <= 0) return status_;
    kill(pid_, sig);
    for (int i = 0; i < 1000; ++i) {
      if (waitpid(pid_, &status_, WNOHANG) == pid_) {
        pid_ = -1;
        return status_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, &status_, 0);
    pid_ = -1;
    return status_;
  }
  // Waits for a normal exit (bounded).
  bool Wait(int seconds) {
    for (int i = 0; i <= seconds * 100 && pid_ > 0; ++i) {
      if (waitpid(pid_, &status_, WNOHANG) == pid_)
        pid_ = -1;
      else if (i < seconds * 100)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return pid_ <= 0;
  }
  nlohmann::json Summary() const {
    std::ifstream in(out_);
    std::string line;
    std::getline(in, line);
    return nlohmann::json::parse(line, nullptr, false);
  }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  std::string out_;
};

hal::dds::DdsOptions Options() {
  config::Config c = DefaultConfig();
  c.hal.dds_config_file = kLoopback;
  hal::dds::DdsOptions d = hal::dds::DdsOptionsFromConfig(c);
  d.history_depth = 64;
  return d;
}

// Arena storage for a DdsHal's stream buffers (glossyd takes it from the memory plan's hal.dds
// line), sized by DdsHal::RequiredBytes.
class HalMemory {
 public:
  explicit HalMemory(const hal::dds::DdsOptions& o)
      : bytes_(hal::dds::DdsHal::RequiredBytes(o)), arena_(std::span<std::byte>(bytes_)) {}
  alloc::Arena& arena() { return arena_; }

 private:
  std::vector<std::byte> bytes_;
  alloc::Arena arena_;
};

struct DdsInstance {
  HalMemory memory{Options()};
  hal::dds::DdsHal hal{Options()};
  std::unique_ptr<Vehicle> vehicle;
  hal::SensorSource& sensors() { return hal; }
  hal::CommandSink& commands() { return hal; }
  std::int64_t timeout_us() const { return 3000000; }
};

struct DdsBackend {
  static constexpr const char* kName = "dds";
  static constexpr bool kReactsToCommands = true;
  std::unique_ptr<DdsInstance> Make() {
    auto inst = std::make_unique<DdsInstance>();
    Status s = inst->hal.Open(inst->memory.arena());
    EXPECT_TRUE(s.ok()) << s.c_str();
    if (!s.ok()) return nullptr;
    inst->vehicle = std::make_unique<Vehicle>(
        "contract", std::vector<std::string>{"--duration", "30", "--time-scale", "4",
                                             "--wait-subscriber", "10"});
    return inst;
  }
};

using Backends = ::testing::Types<DdsBackend>;
INSTANTIATE_TYPED_TEST_SUITE_P(Dds, HalContract, Backends);

TEST(DdsConfig, RefusesMissingOrNonLoopbackConfigurations) {
  std::string xml;
  EXPECT_NE(hal::dds::ReadLoopbackConfig("", xml).message().find("refusing to start"),
            std::string_view::npos);
  EXPECT_NE(hal::dds::ReadLoopbackConfig("/nonexistent.xml", xml).message().find("cannot open"),
            std::string_view::npos);
  const auto path = TempPath("default_dds.xml");
  std::ofstream(path) << "<CycloneDDS><Domain><General><AllowMulticast>true</AllowMulticast></"
                         "General></Domain></CycloneDDS>";
  EXPECT_NE(hal::dds::ReadLoopbackConfig(path.string(), xml).message().find("not a loopback-only"),
            std::string_view::npos);
  // Loopback peers do not make a real interface acceptable, and vice versa.
  std::ofstream(path)
      << R"(<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="eth0"/></Interfaces>
      <AllowMulticast>false</AllowMulticast></General><Discovery><Peers><Peer address="127.0.0.1"/></Peers>
      </Discovery></Domain></CycloneDDS>)";
  EXPECT_NE(hal::dds::ReadLoopbackConfig(path.string(), xml).message().find("other than lo"),
            std::string_view::npos);
  std::ofstream(path)
      << R"(<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast></General><Discovery><Peers><Peer address="10.0.0.7"/></Peers>
      </Discovery></Domain></CycloneDDS>)";
  EXPECT_NE(hal::dds::ReadLoopbackConfig(path.string(), xml).message().find("Peer that is not"),
            std::string_view::npos);
  EXPECT_TRUE(hal::dds::ReadLoopbackConfig(kLoopback, xml).ok());
  // One process, one configuration per domain: a second, different file is refused.
  std::ofstream(path) << xml << "\n<!-- a different file -->\n";
  HalMemory first_memory(Options()), second_memory(Options());
  hal::dds::DdsHal first(Options());
  ASSERT_TRUE(first.Open(first_memory.arena()).ok());
  hal::dds::DdsOptions other = Options();
  other.config_file = path.string();
  hal::dds::DdsHal second(other);
  EXPECT_NE(second.Open(second_memory.arena())
                .message()
                .find("already runs in this process with another configuration"),
            std::string_view::npos);
  EXPECT_EQ(second_memory.arena().used(), 0u) << "a failed Open gives its buffers back";
  // Stream buffers that do not fit the arena are refused before any participant exists.
  alloc::Arena none;
  hal::dds::DdsHal third(Options());
  EXPECT_NE(third.Open(none).message().find("DdsHal stream buffers"), std::string_view::npos);
}

// Reads sonar scans until the vehicle has stopped and nothing arrived for 2 s.
std::uint64_t DrainUntilQuiet(hal::dds::DdsHal& hal, Vehicle& v, int max_seconds) {
  hal::SensorSample s;
  std::uint64_t scans = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(max_seconds);
  bool exited = false;
  while (std::chrono::steady_clock::now() < end) {
    const hal::NextResult r = hal.Next(s, 2000000);
    if (r.outcome == hal::NextOutcome::kSample) {
      if (std::holds_alternative<hal::SonarScan>(s)) ++scans;
      continue;
    }
    if (!exited) exited = v.Wait(0);
    if (exited && r.outcome == hal::NextOutcome::kTimeout) break;
  }
  return scans;
}

TEST(DdsDelivery, TenHertzSonarOverSixtySecondsDeliversAtLeast999Permille) {
  HalMemory memory(Options());
  hal::dds::DdsHal hal(Options());
  ASSERT_TRUE(hal.Open(memory.arena()).ok());
  Vehicle v("delivery", {"--duration", "60", "--wait-subscriber", "15"});
  const std::uint64_t scans = DrainUntilQuiet(hal, v, 120);
  const nlohmann::json summary = v.Summary();
  ASSERT_TRUE(summary.is_object()) << "no summary from the vehicle";
  const std::uint64_t published = summary["published"]["sonar"].get<std::uint64_t>();
  const hal::StreamStats& st = static_cast<hal::SensorSource&>(hal).Stats(hal::Stream::kSonar);
  std::printf("sonar: published %llu, delivered %llu, missed %llu, gaps %llu, dds lost %llu\n",
              static_cast<unsigned long long>(published),
              static_cast<unsigned long long>(st.delivered),
              static_cast<unsigned long long>(st.missed), static_cast<unsigned long long>(st.gaps),
              static_cast<unsigned long long>(hal.ReaderStats(hal::Stream::kSonar).samples_lost));
  const hal::dds::DdsReaderStats reader = hal.ReaderStats(hal::Stream::kSonar);
  std::printf("sonar buffer: capacity %llu, high-water %llu, overflows %llu\n",
              static_cast<unsigned long long>(reader.buffer.capacity),
              static_cast<unsigned long long>(reader.buffer.high_water),
              static_cast<unsigned long long>(reader.buffer.overflows));
  EXPECT_EQ(reader.buffer.capacity, Options().buffer_depth);
  EXPECT_GE(reader.buffer.high_water, 1u);
  EXPECT_EQ(reader.buffer.overflows, reader.local_overflows);
  EXPECT_EQ(published, 600U);
  EXPECT_EQ(scans, st.delivered);
  EXPECT_GE(static_cast<double>(st.delivered), 0.999 * static_cast<double>(published));
  EXPECT_EQ(st.delivered + st.missed, published) << "every scan is delivered or counted missing";
}

TEST(DdsDelivery, SurvivesAVehicleRestartAndReportsTheGap) {
  HalMemory memory(Options());
  hal::dds::DdsHal hal(Options());
  ASSERT_TRUE(hal.Open(memory.arena()).ok());
  hal::SensorSource& src = hal;
  auto read_for = [&](double seconds) {
    hal::SensorSample s;
    std::uint64_t scans = 0;
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int>(seconds * 1000));
    while (std::chrono::steady_clock::now() < end) {
      if (hal.Next(s, 200000).outcome == hal::NextOutcome::kSample &&
          std::holds_alternative<hal::SonarScan>(s))
        ++scans;
    }
    return scans;
  };
  std::uint64_t before = 0, after = 0;
  {
    Vehicle v("restart1", {"--duration", "60", "--wait-subscriber", "15"});
    before = read_for(4.0);
    v.Stop(SIGKILL);
  }
  read_for(1.5);  // the vehicle is gone: nothing arrives, nothing breaks
  const std::uint64_t delivered_before_restart = src.Stats(hal::Stream::kSonar).delivered;
  {
    Vehicle v("restart2", {"--duration", "60", "--wait-subscriber", "15"});
    after = read_for(4.0);
    v.Stop(SIGTERM);
  }
  const hal::StreamStats& st = src.Stats(hal::Stream::kSonar);
  std::printf("before %llu, after %llu, missed %llu, gaps %llu, largest gap %.2f s\n",
              static_cast<unsigned long long>(before), static_cast<unsigned long long>(after),
              static_cast<unsigned long long>(st.missed), static_cast<unsigned long long>(st.gaps),
              static_cast<double>(st.largest_gap_us) * 1e-6);
  EXPECT_GT(before, 10U);
  EXPECT_GT(after, 10U) << "delivery resumes after the restart";
  EXPECT_GT(st.delivered, delivered_before_restart);
  EXPECT_GE(st.gaps, 1U);
  EXPECT_GE(st.largest_gap_us, 1500000) << "the outage shows as a stamp gap";
  EXPECT_GE(st.missed, 10U) << "scans not produced during the outage are counted missing";
  EXPECT_EQ(st.TotalRejected(), 0U);
}

}  // namespace
}  // namespace glossy::testing
