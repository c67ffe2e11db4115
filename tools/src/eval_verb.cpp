// SPDX-License-Identifier: MIT
// glossy eval: every (world, method, seed) mission as its own glossyd process, then Table I,
// results.csv and the figures (docs/evaluation.md); glossy eval --compare A B.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <filesystem>
#include <iterator>
#include <limits>
#include <new>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "alloc/arena.hpp"
#include "features/kdtree.hpp"
#include "firmware_app/evaluation.hpp"
#include "firmware_app/number_option.hpp"
#include "hal/sim/world.hpp"
#include "io/file.hpp"
#include "io/ply.hpp"
#include "tools/eval.hpp"
#include "tools/verbs.hpp"

extern char** environ;

namespace glossy::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using ojson = nlohmann::ordered_json;

constexpr const char* kUsage =
    "usage: glossy eval --world FILE[,FILE...] --methods M[,M...] --seeds A-B|A,B,C --out DIR\n"
    "                   [--submaps N] [--jobs N] [--glossyd PATH] [--config FILE]\n"
    "                   [--set path=value]...\n"
    "       glossy eval --compare DIR_A DIR_B\n"
    "Flies every (world, method, seed) mission as its own glossyd process (glossyd --hal sim\n"
    "--quiet --world W --seed S --method M [--submaps N] --set web.enabled=false [--config,\n"
    "--set...] --out DIR/runs/W-M-S; its stdout and stderr in DIR/runs/W-M-S/log), at most\n"
    "--jobs at once, started in the order world, method, seed, with a progress line per finished\n"
    "run. Writes DIR/results.csv (one row per run, byte-identical for the same configuration),\n"
    "DIR/table.md (Table I: mean ± sample sd per method over the seeds, and the paired difference\n"
    "of ours against each other method with a 95 % interval), DIR/summary.json, and with gnuplot\n"
    "DIR/plots/fig7_u_r.png, fig10_closures_observed.png and fig9_error_topview.png. A failed run\n"
    "(non-zero exit, missing, invalid or another run's metrics.json) is shown with the tail of "
    "its\n"
    "log, enters no mean and makes the exit code 1. SIGINT/SIGTERM stops the running missions and\n"
    "gnuplot (exit 1).\n"
    "  --world FILE     world files; W is the file name without its extension\n"
    "  --methods M      ours, no_revisit, random_revisit, dead_reckoning (the table's row order)\n"
    "  --seeds S        1-10, 1,3,5 or both (1-3,7); at most 10000\n"
    "  --submaps N      mission.submaps of every run (1 <= N <= 100000; default: configuration)\n"
    "  --jobs N         missions at once (1 <= N <= 64, default 2)\n"
    "  --glossyd PATH   the glossyd to run (default: firmware_app/glossyd of glossy's build tree)\n"
    "--compare reads DIR_A/results.csv and DIR_B/results.csv and prints per world and method\n"
    "each metric's mean in A and B and the change B - A (and in %), and the runs in only one.\n"
    "docs/evaluation.md describes the outputs and the statistics.\n";

int Usage(const std::string& message) { return UsageError("eval", message, kUsage); }

// The most lines of a failed run's log shown.
constexpr int kTailLines = 20;
// Points of the Fig. 9 top view at most (an even subsample of the estimated cloud).
constexpr std::size_t kMaxTopViewPoints = 50000;
// After SIGTERM, how long stopped missions get to write their outputs before SIGKILL.
constexpr double kStopGraceS = 10;
// Largest events.jsonl and results.csv read.
constexpr std::uint64_t kMaxEventsBytes = 256ull << 20;
constexpr std::uint64_t kMaxCsvBytes = 64ull << 20;

struct World {
  std::string path;
  std::string name;      // the file's stem: the world column and the run directories
  std::string declared;  // the file's "name": what glossyd writes into metrics.json's world
};

struct Run {
  std::size_t world = 0;
  std::string method;
  std::uint64_t seed = 0;
  std::string name, dir, log;
  pid_t pid = -1;  // while running
  Clock::time_point start;
  double seconds = 0;
  bool finished = false, ok = false;
  std::string reason;  // why it failed
  eval::RunMetrics metrics;
  std::vector<eval::SubmapPoint> events;
};

std::string Path(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

bool IsExecutable(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// glossyd of the build tree glossy is in: <build>/tools/glossy → <build>/firmware_app/glossyd.
std::string DefaultGlossyd() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "firmware_app/glossyd";
  return (self.parent_path().parent_path() / "firmware_app" / "glossyd").string();
}

// The first directory of PATH holding an executable `name`, or "".
std::string FindOnPath(const char* name) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return "";
  std::string_view rest = path;
  for (;;) {
    const std::size_t colon = rest.find(':');
    const std::string dir(rest.substr(0, colon));
    const std::string candidate = Path(dir.empty() ? "." : dir, name);
    if (IsExecutable(candidate)) return candidate;
    if (colon == std::string_view::npos) return "";
    rest.remove_prefix(colon + 1);
  }
}

// The last `lines` lines of a file (read from at most its last 64 KiB).
std::string Tail(const std::string& path, int lines) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return "";
  std::string text;
  if (std::fseek(f, 0, SEEK_END) == 0) {
    const long size = std::ftell(f);
    const long from = std::max(0L, size - 65536L);
    if (std::fseek(f, from, SEEK_SET) == 0) {
      char buffer[4096];
      std::size_t n;
      while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
    }
  }
  std::fclose(f);
  while (!text.empty() && text.back() == '\n') text.pop_back();
  if (text.empty()) return text;
  std::size_t at = text.size();
  for (int k = 0; k < lines && at != std::string::npos && at > 0; ++k) {
    at = text.rfind('\n', at - 1);
  }
  return at == std::string::npos ? text : text.substr(at + 1);
}

// Starts `argv[0]` (searched on PATH when `search`) with stdin from /dev/null, stdout and stderr
// to `log`, the default disposition of the signals glossy eval handles and no blocked signal.
Status Spawn(const std::vector<std::string>& args, const std::string& log, bool search,
             pid_t& pid) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&actions);
  posix_spawnattr_init(&attr);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  for (int s : {SIGINT, SIGTERM, SIGCHLD, SIGPIPE, SIGHUP}) sigaddset(&defaults, s);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  const int e = search ? posix_spawnp(&pid, argv[0], &actions, &attr, argv.data(), environ)
                       : posix_spawn(&pid, argv[0], &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (e != 0) {
    pid = -1;
    return Status::Error(ErrorCode::kUnavailable, "cannot start %s: %s", args[0].c_str(),
                         std::strerror(e));
  }
  return Status::Ok();
}

// "exited with code 1", "was killed by signal 11 (Segmentation fault)".
std::string DescribeExit(int status) {
  char b[128];
  if (WIFEXITED(status)) {
    std::snprintf(b, sizeof b, "exited with code %d", WEXITSTATUS(status));
  } else if (WIFSIGNALED(status)) {
    std::snprintf(b, sizeof b, "was killed by signal %d (%s)", WTERMSIG(status),
                  strsignal(WTERMSIG(status)));
  } else {
    std::snprintf(b, sizeof b, "ended with wait status %d", status);
  }
  return b;
}

// Reads a finished run's metrics.json (which must name the run: its method, seed and `world`,
// the world file's name) and events.jsonl; a failure is the run's failure.
void Collect(Run& run, int status, std::string_view world) {
  run.seconds = std::chrono::duration<double>(Clock::now() - run.start).count();
  run.finished = true;
  run.pid = -1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    run.reason = "glossyd " + DescribeExit(status);
    return;
  }
  const std::string metrics_path = Path(run.dir, "metrics.json");
  Result<std::string> text = io::ReadRegularFile(metrics_path, io::kMaxJsonFileBytes, "metrics");
  if (!text.ok()) {
    run.reason = text.status().c_str();
    return;
  }
  Result<eval::RunMetrics> m = eval::ParseMetrics(*text, metrics_path);
  if (!m.ok()) {
    run.reason = m.status().c_str();
    return;
  }
  if (Status s = eval::CheckRunIdentity(*m, metrics_path, world, run.method, run.seed); !s.ok()) {
    run.reason = s.c_str();
    return;
  }
  if (m->end == "back_end_error" || m->end == "capacity_exhausted" || m->end == "signal") {
    run.reason = metrics_path + ": the mission ended with " + m->end;
    return;
  }
  const std::string events_path = Path(run.dir, "events.jsonl");
  Result<std::string> events = io::ReadRegularFile(events_path, kMaxEventsBytes, "events");
  if (!events.ok()) {
    run.reason = events.status().c_str();
    return;
  }
  Result<std::vector<eval::SubmapPoint>> points = eval::ParseSubmapEvents(*events, events_path);
  if (!points.ok()) {
    run.reason = points.status().c_str();
    return;
  }
  run.metrics = std::move(*m);
  run.events = std::move(*points);
  run.ok = true;
}

std::string Eta(double seconds) {
  char b[32];
  if (seconds < 60) {
    std::snprintf(b, sizeof b, "%.0f s", seconds);
  } else {
    std::snprintf(b, sizeof b, "%.0f min", std::ceil(seconds / 60));
  }
  return b;
}

// Kills (SIGTERM, then SIGKILL after the grace time) and reaps every child still running: on a
// signal, and when an exception leaves the runner.
class Children {
 public:
  explicit Children(std::vector<Run>& runs) : runs_(runs) {}
  Children(const Children&) = delete;
  Children& operator=(const Children&) = delete;
  ~Children() { StopAll(nullptr); }

  // Sends SIGTERM to every running child by its PID and waits for them; a SIGINT/SIGTERM in
  // `signals` while waiting (or the grace time) escalates to SIGKILL. Returns how many were
  // running.
  std::size_t StopAll(const sigset_t* signals) {
    std::size_t stopped = 0;
    for (Run& r : runs_) {
      if (r.pid > 0) {
        ::kill(r.pid, SIGTERM);
        ++stopped;
      }
    }
    const Clock::time_point deadline =
        Clock::now() +
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kStopGraceS));
    bool killed = false;
    for (;;) {
      bool any = false;
      for (Run& r : runs_) {
        if (r.pid <= 0) continue;
        int status = 0;
        const pid_t w = ::waitpid(r.pid, &status, WNOHANG);
        if (w == r.pid || (w < 0 && errno == ECHILD)) {
          r.pid = -1;
          r.finished = true;
          r.reason = "stopped";
        } else {
          any = true;
        }
      }
      if (!any) return stopped;
      bool again = false;
      if (signals != nullptr) {
        const timespec wait{0, 100000000};
        const int s = sigtimedwait(signals, nullptr, &wait);
        again = s == SIGINT || s == SIGTERM;
      } else {
        const timespec wait{0, 100000000};
        nanosleep(&wait, nullptr);
      }
      if (!killed && (again || Clock::now() > deadline)) {
        for (Run& r : runs_)
          if (r.pid > 0) ::kill(r.pid, SIGKILL);
        killed = true;
      }
    }
  }

 private:
  std::vector<Run>& runs_;
};

// Blocks SIGINT, SIGTERM and SIGCHLD for the whole evaluation: they are taken with sigtimedwait
// while it waits for children and between its steps (Pending), so a signal never kills it
// halfway and none is lost between a check and a wait. Restores the mask after (stdout and stderr
// flushed first: a signal still pending then ends the process with its default action).
class BlockedSignals {
 public:
  BlockedSignals() {
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    sigemptyset(&dfl.sa_mask);
    sigaction(SIGCHLD, &dfl, nullptr);  // not SIG_IGN: children must stay waitable
    sigemptyset(&set_);
    for (int s : {SIGINT, SIGTERM, SIGCHLD}) sigaddset(&set_, s);
    sigemptyset(&stop_);
    for (int s : {SIGINT, SIGTERM}) sigaddset(&stop_, s);
    sigprocmask(SIG_BLOCK, &set_, &old_);
  }
  ~BlockedSignals() {
    std::fflush(stdout);
    std::fflush(stderr);
    sigprocmask(SIG_SETMASK, &old_, nullptr);
  }
  BlockedSignals(const BlockedSignals&) = delete;
  BlockedSignals& operator=(const BlockedSignals&) = delete;
  // SIGINT, SIGTERM and SIGCHLD: what the waits take.
  [[nodiscard]] const sigset_t& Set() const { return set_; }
  // A pending SIGINT or SIGTERM, taken (0: none): the check between two steps.
  [[nodiscard]] int Pending() const {
    const timespec now{0, 0};
    const int s = sigtimedwait(&stop_, nullptr, &now);
    return s == SIGINT || s == SIGTERM ? s : 0;
  }

 private:
  sigset_t set_, stop_, old_;
};

const char* SignalName(int s) { return s == SIGINT ? "SIGINT" : "SIGTERM"; }

struct Options {
  std::vector<World> worlds;
  std::vector<std::string> methods;
  std::vector<std::uint64_t> seeds;
  std::string submaps;  // "" : the configuration's
  int jobs = 2;
  std::string glossyd, out;
  firmware_app::ConfigArgs config;
};

std::vector<std::string> ChildArgs(const Options& o, const Run& r) {
  std::vector<std::string> a = {o.glossyd,  "--hal",
                                "sim",      "--quiet",
                                "--world",  o.worlds[r.world].path,
                                "--seed",   std::to_string(r.seed),
                                "--method", r.method};
  if (!o.submaps.empty()) {
    a.emplace_back("--submaps");
    a.push_back(o.submaps);
  }
  if (!o.config.load.file.empty()) {
    a.emplace_back("--config");
    a.push_back(o.config.load.file);
  }
  a.emplace_back("--set");
  a.emplace_back("web.enabled=false");
  for (const std::string& s : o.config.load.overrides) {
    a.emplace_back("--set");
    a.push_back(s);
  }
  a.emplace_back("--out");
  a.push_back(r.dir);
  return a;
}

void ReportFinished(const Options& o, const Run& r, std::size_t k, std::size_t n, double mean_s) {
  const std::string& world = o.worlds[r.world].name;
  std::string eta = "done";
  if (k < n) {
    eta = "ETA " + Eta(mean_s * static_cast<double>(n - k) / static_cast<double>(o.jobs));
  }
  if (r.ok) {
    std::fprintf(stderr,
                 "[%zu/%zu] %s %s %llu: ok in %.1f s, c2c %.3f m, closures %.0f (%.0f wrong) — "
                 "%s\n",
                 k, n, world.c_str(), r.method.c_str(), static_cast<unsigned long long>(r.seed),
                 r.seconds, r.metrics[eval::Metric::kC2cMean],
                 r.metrics[eval::Metric::kLoopsAccepted], r.metrics[eval::Metric::kLoopsWrong],
                 eta.c_str());
    return;
  }
  std::fprintf(stderr, "[%zu/%zu] %s %s %llu: FAILED in %.1f s: %s — %s\n", k, n, world.c_str(),
               r.method.c_str(), static_cast<unsigned long long>(r.seed), r.seconds,
               r.reason.c_str(), eta.c_str());
  const std::string tail = Tail(r.log, kTailLines);
  if (tail.empty()) {
    std::fprintf(stderr, "  %s is empty\n", r.log.c_str());
    return;
  }
  std::fprintf(stderr, "  last %d lines of %s:\n", kTailLines, r.log.c_str());
  std::size_t at = 0;
  while (at <= tail.size() && !tail.empty()) {
    const std::size_t nl = std::min(tail.find('\n', at), tail.size());
    std::fprintf(stderr, "  | %.*s\n", static_cast<int>(nl - at), tail.data() + at);
    at = nl + 1;
  }
}

// Flies every run; returns the signal that stopped them (0: all finished).
int FlyAll(const Options& o, std::vector<Run>& runs, const BlockedSignals& blocked) {
  if (const int s = blocked.Pending(); s != 0) {
    std::fprintf(stderr, "glossy eval: %s: no mission started\n", SignalName(s));
    return s;
  }
  Children children(runs);
  const std::size_t n = runs.size();
  std::size_t next = 0, running = 0, finished = 0;
  double total_s = 0;
  auto done = [&](Run& r) {
    ++finished;
    total_s += r.seconds;
    ReportFinished(o, r, finished, n, total_s / static_cast<double>(finished));
  };
  while (finished < n) {
    while (running < static_cast<std::size_t>(o.jobs) && next < n) {
      Run& r = runs[next++];
      // Outputs of an earlier evaluation are never read as this one's.
      std::error_code ec;
      const char* step = "cannot remove the previous run";
      fs::remove_all(r.dir, ec);
      if (!ec) {
        step = "cannot create";
        fs::create_directories(r.dir, ec);
      }
      r.start = Clock::now();
      if (ec) {
        r.finished = true;
        r.reason = r.dir + ": " + step + ": " + ec.message();
        done(r);
        continue;
      }
      if (Status s = Spawn(ChildArgs(o, r), r.log, false, r.pid); !s.ok()) {
        r.finished = true;
        r.reason = s.c_str();
        done(r);
        continue;
      }
      ++running;
    }
    if (running == 0) continue;
    const timespec wait{0, 250000000};
    const int s = sigtimedwait(&blocked.Set(), nullptr, &wait);
    if (s == SIGINT || s == SIGTERM) {
      const std::size_t stopped = children.StopAll(&blocked.Set());
      std::fprintf(stderr, "glossy eval: %s: stopped %zu running mission%s; %zu of %zu finished\n",
                   SignalName(s), stopped, stopped == 1 ? "" : "s", finished, n);
      return s;
    }
    for (Run& r : runs) {
      if (r.pid <= 0) continue;
      int status = 0;
      const pid_t w = ::waitpid(r.pid, &status, WNOHANG);
      if (w == 0 || (w < 0 && errno == EINTR)) continue;
      if (w < 0) {  // not waitable (ECHILD): reported as failed, never waited on again
        const int e = errno;
        r.seconds = std::chrono::duration<double>(Clock::now() - r.start).count();
        r.finished = true;
        r.reason =
            "glossyd (PID " + std::to_string(r.pid) + ") cannot be waited for: " + std::strerror(e);
        r.pid = -1;
      } else {
        Collect(r, status, o.worlds[r.world].declared);
      }
      --running;
      done(r);
    }
  }
  return 0;
}

// Waits for the child `name` (`pid`). On SIGINT or SIGTERM stops it as the missions are stopped
// (SIGTERM, SIGKILL after the grace time or on a second signal), reaps it and returns the signal;
// else 0 with its wait status in `status`. A child that cannot be waited for is an error.
Result<int> WaitOrStop(const char* name, pid_t pid, const BlockedSignals& blocked, int& status) {
  for (;;) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) return 0;
    if (w < 0 && errno != EINTR) {
      const int e = errno;
      return Status::Error(ErrorCode::kUnavailable, "%s (PID %d) cannot be waited for: %s", name,
                           static_cast<int>(pid), std::strerror(e));
    }
    const timespec wait{0, 250000000};
    const int s = sigtimedwait(&blocked.Set(), nullptr, &wait);
    if (s == SIGINT || s == SIGTERM) {
      std::vector<Run> child(1);
      child[0].pid = pid;
      Children(child).StopAll(&blocked.Set());
      return s;
    }
  }
}

// The mean over `series` at each index (NaN where none has a finite value). With `hold`, a
// series that ended (a mission that stopped early) counts with its last value after its end:
// for totals so far (loop closures, observed fraction), which a stopped mission keeps.
std::vector<double> MeanSeries(const std::vector<std::vector<double>>& series, bool hold) {
  std::size_t length = 0;
  for (const auto& s : series) length = std::max(length, s.size());
  std::vector<double> mean(length, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < length; ++i) {
    double sum = 0;
    std::size_t count = 0;
    for (const auto& s : series) {
      const double v =
          i < s.size() ? s[i]
                       : (hold && !s.empty() ? s.back() : std::numeric_limits<double>::quiet_NaN());
      if (std::isfinite(v)) {
        sum += v;
        ++count;
      }
    }
    if (count > 0) mean[i] = sum / static_cast<double>(count);
  }
  return mean;
}

// A data file: "# submap method..." then one row per submap (1-based), "?" where missing.
std::string SeriesFile(const std::vector<std::string>& methods,
                       const std::vector<std::vector<double>>& by_method) {
  std::string out = "# submap";
  for (const std::string& m : methods) out += " " + m;
  out += '\n';
  std::size_t length = 0;
  for (const auto& s : by_method) length = std::max(length, s.size());
  for (std::size_t i = 0; i < length; ++i) {
    out += std::to_string(i + 1);
    for (const auto& s : by_method) {
      char b[32];
      if (i < s.size() && std::isfinite(s[i])) {
        std::snprintf(b, sizeof b, " %.9g", s[i]);
      } else {
        std::snprintf(b, sizeof b, " ?");
      }
      out += b;
    }
    out += '\n';
  }
  return out;
}

// `s` inside a gnuplot single-quoted string.
std::string GpQuoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

std::string PlotLines(const std::string& file, const std::vector<std::string>& methods) {
  std::string out = "plot ";
  for (std::size_t m = 0; m < methods.size(); ++m) {
    if (m > 0) out += ", \\\n     ";
    out += GpQuoted(file) + " using 1:" + std::to_string(m + 2) +
           " with linespoints lw 2 pt 7 ps 0.6 title " + GpQuoted(methods[m]);
  }
  return out + "\n";
}

// The estimated cloud of `run` coloured by its nearest-neighbour distance to the true cloud,
// an even subsample of at most kMaxTopViewPoints, sorted by error (the largest drawn last):
// "x y error" rows. Returns the 95th percentile of the errors shown in `p95`.
Status TopView(const Run& run, std::string& data, double& p95, std::size_t& shown) {
  io::PlyReadOptions po;
  po.faces = false;
  Result<io::PlyData> est = io::ReadPly(Path(run.dir, "map.ply"), "point-cloud", po);
  if (!est.ok()) return est.status();
  Result<io::PlyData> tru = io::ReadPly(Path(run.dir, "map_truth.ply"), "point-cloud", po);
  if (!tru.ok()) return tru.status();
  if (est->vertices.empty() || tru->vertices.empty()) {
    return Status::Error(ErrorCode::kFailedPrecondition, "%s: an empty cloud", run.dir.c_str());
  }
  std::vector<Eigen::Vector3f> truth;
  truth.reserve(tru->vertices.size());
  for (const auto& v : tru->vertices) {
    truth.emplace_back(static_cast<float>(v[0]), static_cast<float>(v[1]),
                       static_cast<float>(v[2]));
  }
  std::vector<std::byte> memory(features::KdTree::RequiredBytes(truth.size()));
  alloc::Arena arena(memory);
  features::KdTree tree;
  GLOSSY_RETURN_IF_ERROR(tree.Init(arena, truth.size()));
  GLOSSY_RETURN_IF_ERROR(tree.Build(truth));
  const std::size_t n = est->vertices.size();
  const std::size_t stride = (n + kMaxTopViewPoints - 1) / kMaxTopViewPoints;
  struct Point {
    double x, y, error;
  };
  std::vector<Point> points;
  for (std::size_t i = 0; i < n; i += stride) {
    const auto& v = est->vertices[i];
    const Eigen::Vector3f q(static_cast<float>(v[0]), static_cast<float>(v[1]),
                            static_cast<float>(v[2]));
    std::uint32_t index = 0;
    float sq = 0;
    if (!tree.Nearest1(q, &index, &sq)) continue;
    points.push_back({v[0], v[1], std::sqrt(static_cast<double>(sq))});
  }
  std::stable_sort(points.begin(), points.end(),
                   [](const Point& a, const Point& b) { return a.error < b.error; });
  shown = points.size();
  const std::size_t k95 =
      points.empty() ? 0
                     : static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(shown))) - 1;
  p95 = points.empty() ? 0 : points[std::min(k95, shown - 1)].error;
  data = "# x_m y_m nearest_neighbour_distance_m\n";
  char b[96];
  for (const Point& p : points) {
    std::snprintf(b, sizeof b, "%.6g %.6g %.6g\n", p.x, p.y, p.error);
    data += b;
  }
  return Status::Ok();
}

// True when some value of `series` is finite: a line gnuplot can draw.
bool AnyFinite(const std::vector<std::vector<double>>& series) {
  for (const auto& s : series) {
    if (std::any_of(s.begin(), s.end(), [](double v) { return std::isfinite(v); })) return true;
  }
  return false;
}

constexpr const char* kPngs[] = {"fig7_u_r.png", "fig10_closures_observed.png",
                                 "fig9_error_topview.png"};
constexpr const char* kNotMade = "not made: the evaluation was interrupted";

// Writes the data files and plots.gp into DIR/plots and runs gnuplot on it. Returns what became
// of the plots: "written", "written without fig9", "skipped: …" (no gnuplot, no successful run),
// "not made: …" (a SIGINT or SIGTERM, then in `interrupted`; no PNG is left) or "failed: …".
std::string Plot(const Options& o, const std::vector<Run>& runs, const BlockedSignals& blocked,
                 int& interrupted) {
  const std::string dir = Path(o.out, "plots");
  // Figs. 7 and 10 have a panel per world with a successful run: gnuplot refuses to scale a
  // panel without a point ("all points y value undefined").
  std::vector<std::size_t> shown_worlds;
  for (std::size_t w = 0; w < o.worlds.size(); ++w) {
    if (std::any_of(runs.begin(), runs.end(), [w](const Run& r) { return r.world == w && r.ok; })) {
      shown_worlds.push_back(w);
    } else {
      std::fprintf(stderr, "glossy eval: no run of %s succeeded: it is in no plot\n",
                   o.worlds[w].name.c_str());
    }
  }
  if (shown_worlds.empty()) return "skipped: no run succeeded";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return "failed: " + dir + ": cannot create: " + ec.message();
  std::vector<Status> written;
  std::string gp = "# glossy eval: Figs. 7, 10 and 9 from the data files beside this script.\ncd " +
                   GpQuoted(fs::absolute(dir).string()) +
                   "\n"
                   "png = (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) ? 'pngcairo' : 'png'\n";
  const std::size_t nw = shown_worlds.size();
  // Fig. 7: U_r over submaps per method (mean over the seeds).
  gp += "reset\nset datafile missing '?'\nset terminal @png noenhanced size " +
        std::to_string(560 * nw) + ",420\nset output 'fig7_u_r.png'\n" + "set multiplot layout 1," +
        std::to_string(nw) +
        " title 'U_r over submaps (mean over seeds)'\n"
        "set xlabel 'submap'\nset ylabel 'U_r'\nset key left top\nset grid\n";
  std::string fig10 = "reset\nset datafile missing '?'\nset terminal @png noenhanced size 1120," +
                      std::to_string(420 * nw) +
                      "\nset output 'fig10_closures_observed.png'\n"
                      "set multiplot layout " +
                      std::to_string(nw) +
                      ",2 title 'Loop closures and observed fraction over submaps (mean over "
                      "seeds)'\nset xlabel 'submap'\nset key left top\nset grid\n";
  for (const std::size_t w : shown_worlds) {
    const std::string& world = o.worlds[w].name;
    std::vector<std::vector<double>> ur, closures, observed;
    for (const std::string& method : o.methods) {
      std::vector<std::vector<double>> ur_runs, closure_runs, observed_runs;
      for (const Run& r : runs) {
        if (r.world != w || r.method != method || !r.ok) continue;
        ur_runs.push_back(r.metrics.u_r_history);
        std::vector<double> c, f;
        double sum = 0;
        for (const eval::SubmapPoint& p : r.events) {
          const auto i = static_cast<std::size_t>(p.submap);
          if (i >= c.size()) {
            c.resize(i + 1, std::numeric_limits<double>::quiet_NaN());
            f.resize(i + 1, std::numeric_limits<double>::quiet_NaN());
          }
          sum += static_cast<double>(p.loop_accepted);
          c[i] = sum;
          // The definition of metrics.json's map.observed_fraction: known / volume voxels.
          f[i] = r.metrics.map_voxels == 0 ? std::numeric_limits<double>::quiet_NaN()
                                           : static_cast<double>(p.known_voxels) /
                                                 static_cast<double>(r.metrics.map_voxels);
        }
        closure_runs.push_back(std::move(c));
        observed_runs.push_back(std::move(f));
      }
      ur.push_back(MeanSeries(ur_runs, false));  // over the missions still flying
      closures.push_back(MeanSeries(closure_runs, true));
      observed.push_back(MeanSeries(observed_runs, true));
    }
    const std::string ur_file = "u_r_" + world + ".dat";
    const std::string closures_file = "closures_" + world + ".dat";
    const std::string observed_file = "observed_" + world + ".dat";
    written.push_back(
        firmware_app::WriteFileAtomically(Path(dir, ur_file), SeriesFile(o.methods, ur)));
    written.push_back(firmware_app::WriteFileAtomically(Path(dir, closures_file),
                                                        SeriesFile(o.methods, closures)));
    written.push_back(firmware_app::WriteFileAtomically(Path(dir, observed_file),
                                                        SeriesFile(o.methods, observed)));
    // Integer submap tics (at most ~12), closures from 0 to at least 1 (an all-zero range is
    // empty), fractions and U_r from 0.
    std::size_t length = 1;
    double most_closures = 0;
    for (std::size_t m = 0; m < o.methods.size(); ++m) {
      length = std::max({length, ur[m].size(), closures[m].size()});
      for (double c : closures[m])
        if (std::isfinite(c)) most_closures = std::max(most_closures, c);
    }
    const std::string axes = "set xrange [1:" + std::to_string(std::max<std::size_t>(length, 2)) +
                             "]\nset xtics 1," + std::to_string((length + 11) / 12) + "\n";
    char closure_range[64];
    std::snprintf(closure_range, sizeof closure_range, "set yrange [0:%.0f]\n",
                  std::max(1.0, std::ceil(most_closures * 1.1)));
    // A panel without a finite value (every U_r or voxel count of the world's runs unknown) gets
    // a fixed range: an empty panel, not a gnuplot error.
    const auto from_zero = [](const std::vector<std::vector<double>>& series) {
      return AnyFinite(series) ? "set yrange [0:*]\n" : "set yrange [0:1]\n";
    };
    gp += "set title " + GpQuoted(world) + "\n" + axes + from_zero(ur) +
          PlotLines(ur_file, o.methods);
    fig10 += "set title " + GpQuoted(world + ": accepted loop closures (cumulative)") + "\n" +
             axes + closure_range + "set ylabel 'loop closures'\n" +
             PlotLines(closures_file, o.methods) + "set title " +
             GpQuoted(world + ": observed fraction of the volume") + "\n" + from_zero(observed) +
             "set key right bottom\nset ylabel 'observed fraction'\n" +
             PlotLines(observed_file, o.methods) + "set key left top\n";
  }
  gp += "unset multiplot\n" + fig10 + "unset multiplot\n";
  // Fig. 9: the first world's ours run of the first seed (the first method when ours is not
  // evaluated).
  const bool has_ours = std::find(o.methods.begin(), o.methods.end(), "ours") != o.methods.end();
  const std::string top_method = has_ours ? "ours" : o.methods.front();
  const Run* top = nullptr;
  for (const Run& r : runs) {
    if (r.world == 0 && r.method == top_method && r.seed == o.seeds.front()) top = &r;
  }
  std::string fig9_note;
  if (const int s = blocked.Pending(); s != 0) {  // before the kd-tree of the top view
    interrupted = s;
    return kNotMade;
  }
  if (top == nullptr || !top->ok) {
    fig9_note = "the run " + eval::RunName(o.worlds[0].name, top_method, o.seeds.front()) +
                " failed: no fig9_error_topview.png";
  } else {
    std::string data;
    double p95 = 0;
    std::size_t shown = 0;
    if (Status s = TopView(*top, data, p95, shown); !s.ok()) {
      fig9_note = std::string(s.c_str()) + ": no fig9_error_topview.png";
    } else {
      written.push_back(firmware_app::WriteFileAtomically(Path(dir, "fig9_points.dat"), data));
      char range[64];
      std::snprintf(range, sizeof range, "%.6g", p95 > 0 ? p95 : 1e-3);
      char title[256];
      std::snprintf(title, sizeof title,
                    "%s: estimated cloud, top view, coloured by C2C error (%zu points; C2C mean "
                    "%.4f m)",
                    top->name.c_str(), shown, top->metrics[eval::Metric::kC2cMean]);
      gp +=
          "reset\nset terminal @png noenhanced size 900,800\nset output "
          "'fig9_error_topview.png'\nset title " +
          GpQuoted(title) +
          "\nset size ratio -1\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
          "set cblabel 'nearest-neighbour distance to the true cloud (m)'\n"
          "set palette defined (0 '#2c7bb6', 1 '#abd9e9', 2 '#ffffbf', 3 '#fdae61', 4 "
          "'#d7191c')\nset cbrange [0:" +
          std::string(range) +
          "]\nplot 'fig9_points.dat' using 1:2:3 with points pt 7 ps 0.25 lc palette notitle\n";
    }
  }
  gp += "unset output\n";
  written.push_back(firmware_app::WriteFileAtomically(Path(dir, "plots.gp"), gp));
  for (const Status& s : written) {
    if (!s.ok()) return std::string("failed: ") + s.c_str();
  }
  if (!fig9_note.empty()) std::fprintf(stderr, "glossy eval: %s\n", fig9_note.c_str());
  const std::string gnuplot = FindOnPath("gnuplot");
  if (gnuplot.empty()) {
    std::fprintf(stderr,
                 "glossy eval: gnuplot is not on PATH: no PNGs (the data and %s are written; "
                 "install gnuplot-nox and run gnuplot on it)\n",
                 Path(dir, "plots.gp").c_str());
    return "skipped: gnuplot is not on PATH";
  }
  if (const int s = blocked.Pending(); s != 0) {
    interrupted = s;
    return kNotMade;
  }
  const std::string log = Path(dir, "gnuplot.log");
  pid_t pid = -1;
  if (Status s = Spawn({gnuplot, Path(dir, "plots.gp")}, log, false, pid); !s.ok()) {
    return std::string("failed: ") + s.c_str();
  }
  int status = 0;
  const Result<int> waited = WaitOrStop("gnuplot", pid, blocked, status);
  if (!waited.ok()) return std::string("failed: ") + waited.status().c_str();
  if (*waited != 0) {
    interrupted = *waited;
    for (const char* f : kPngs) fs::remove(Path(dir, f), ec);  // no partial set of figures
    std::fprintf(stderr, "glossy eval: %s: stopped gnuplot; no plots\n", SignalName(*waited));
    return kNotMade;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "glossy eval: gnuplot %s; last lines of %s:\n%s\n",
                 DescribeExit(status).c_str(), log.c_str(), Tail(log, kTailLines).c_str());
    return "failed: gnuplot " + DescribeExit(status);
  }
  return fig9_note.empty() ? "written" : "written without fig9";
}

int Compare(const std::string& dir_a, const std::string& dir_b) {
  std::vector<eval::RunRow> sides[2];
  const std::string dirs[2] = {dir_a, dir_b};
  for (int k = 0; k < 2; ++k) {
    const std::string path = Path(dirs[k], "results.csv");
    Result<std::string> text = io::ReadRegularFile(path, kMaxCsvBytes, "results");
    if (!text.ok()) {
      std::fprintf(stderr, "glossy eval: %s\n", text.status().c_str());
      return firmware_app::kExitFailure;
    }
    Result<std::vector<eval::RunRow>> rows = eval::ParseResultsCsv(*text, path);
    if (!rows.ok()) {
      std::fprintf(stderr, "glossy eval: %s\n", rows.status().c_str());
      return firmware_app::kExitFailure;
    }
    sides[k] = std::move(*rows);
  }
  const eval::Comparison c = eval::Compare(sides[0], sides[1], dir_a, dir_b);
  std::fputs(c.text.c_str(), stderr);
  std::printf("%s\n", c.json.c_str());
  return firmware_app::kExitOk;
}

// A world file's stem names its runs and its rows: no separators of results.csv or paths.
bool GoodName(const std::string& name) {
  if (name.empty()) return false;
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || c == ',' || c == '"' || c == '\'' || c == '/' || c == '\\' || u == 0x7f)
      return false;
  }
  return true;
}

int Eval(int argc, char** argv) {
  // SIGINT and SIGTERM are taken at the waits and between the steps, never in the middle of one.
  const BlockedSignals blocked;
  Options o;
  std::string worlds_text, methods_text, seeds_text;
  std::vector<std::string> compare;
  bool have_jobs = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    std::string error;
    if (o.config.Consume(argc, argv, i, error)) continue;
    if (!error.empty()) return Usage(error);
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    }
    if (a == "--compare") {
      if (i + 2 >= argc) return Usage("--compare needs DIR_A and DIR_B");
      compare = {argv[i + 1], argv[i + 2]};
      i += 2;
      continue;
    }
    if (a != "--world" && a != "--methods" && a != "--seeds" && a != "--submaps" && a != "--jobs" &&
        a != "--glossyd" && a != "--out") {
      return Usage("unknown option '" + a + "'");
    }
    if (i + 1 >= argc) return Usage(a + " needs a value");
    const char* v = argv[++i];
    if (a == "--world") {
      if (!worlds_text.empty()) worlds_text += ',';
      worlds_text += v;
    } else if (a == "--methods") {
      methods_text = v;
    } else if (a == "--seeds") {
      seeds_text = v;
    } else if (a == "--glossyd") {
      o.glossyd = v;
    } else if (a == "--out") {
      o.out = v;
    } else if (a == "--submaps") {
      const Result<std::uint64_t> n =
          firmware_app::ParseOption(a, v, firmware_app::OptionRange<std::uint64_t>{1, 100000});
      if (!n.ok()) return Usage(n.status().c_str());
      o.submaps = std::to_string(*n);
    } else {
      const Result<int> n = firmware_app::ParseOption(a, v, firmware_app::OptionRange<int>{1, 64});
      if (!n.ok()) return Usage(n.status().c_str());
      o.jobs = *n;
      have_jobs = true;
    }
  }
  if (!compare.empty()) {
    if (!worlds_text.empty() || !methods_text.empty() || !seeds_text.empty() || !o.out.empty() ||
        !o.submaps.empty() || have_jobs || !o.glossyd.empty() || !o.config.load.file.empty() ||
        !o.config.load.overrides.empty()) {
      return Usage("--compare DIR_A DIR_B takes no other option");
    }
    return Compare(compare[0], compare[1]);
  }
  if (worlds_text.empty() || methods_text.empty() || seeds_text.empty() || o.out.empty()) {
    return Usage("needs --world, --methods, --seeds and --out (or --compare DIR_A DIR_B)");
  }
  Result<std::vector<std::string>> world_files = eval::SplitList("--world", worlds_text);
  if (!world_files.ok()) return Usage(world_files.status().c_str());
  Result<std::vector<std::string>> methods = eval::ParseMethods(methods_text);
  if (!methods.ok()) return Usage(methods.status().c_str());
  Result<std::vector<std::uint64_t>> seeds = eval::ParseSeeds(seeds_text);
  if (!seeds.ok()) return Usage(seeds.status().c_str());
  o.methods = std::move(*methods);
  o.seeds = std::move(*seeds);
  std::set<std::string> names;
  for (const std::string& f : *world_files) {
    const std::string name = fs::path(f).stem().string();
    if (!GoodName(name)) {
      return Usage("--world " + f + ": the file name '" + name +
                   "' cannot name runs (no spaces, commas, quotes or slashes)");
    }
    if (!names.insert(name).second) {
      return Usage("--world: two world files are named '" + name + "'");
    }
    o.worlds.push_back({f, name, ""});
  }
  for (const World& w : o.worlds) {
    std::error_code ec;
    if (!fs::exists(w.path, ec)) {
      std::fprintf(stderr, "glossy eval: --world %s: no such file\n", w.path.c_str());
      return firmware_app::kExitFailure;
    }
    if (!fs::is_regular_file(w.path, ec)) {
      std::fprintf(stderr, "glossy eval: --world %s: not a regular file\n", w.path.c_str());
      return firmware_app::kExitFailure;
    }
  }
  // Loaded as glossyd loads them: an invalid world fails here, not in every run, and its name is
  // the world metrics.json must name.
  for (World& w : o.worlds) {
    hal::sim::World loaded;
    if (Status s = hal::sim::LoadWorld(w.path, loaded); !s.ok()) {
      std::fprintf(stderr, "glossy eval: --world %s\n", s.c_str());
      return firmware_app::kExitFailure;
    }
    w.declared = loaded.name;
  }
  // The configuration every run gets, checked once here rather than failing every run.
  {
    firmware_app::ConfigArgs check = o.config;
    check.load.overrides.emplace_back("web.enabled=false");
    if (!o.submaps.empty()) check.load.overrides.push_back("mission.submaps=" + o.submaps);
    config::Config c;
    if (!firmware_app::LoadOrReport("glossy eval", check, c)) return firmware_app::kExitFailure;
  }
  if (o.glossyd.empty()) o.glossyd = DefaultGlossyd();
  if (!IsExecutable(o.glossyd)) {
    std::fprintf(stderr,
                 "glossy eval: glossyd: %s is not an executable file (give --glossyd PATH)\n",
                 o.glossyd.c_str());
    return firmware_app::kExitFailure;
  }
  std::error_code ec;
  fs::create_directories(Path(o.out, "runs"), ec);
  if (ec) {
    std::fprintf(stderr, "glossy eval: --out %s: cannot create %s: %s\n", o.out.c_str(),
                 Path(o.out, "runs").c_str(), ec.message().c_str());
    return firmware_app::kExitFailure;
  }
  // The previous evaluation's results and plots go first: an interrupted evaluation leaves none.
  for (const char* f : {"results.csv", "table.md", "summary.json"}) fs::remove(Path(o.out, f), ec);
  {
    const std::string plots_dir = Path(o.out, "plots");
    std::vector<fs::path> old;
    for (fs::directory_iterator it(plots_dir, ec), end; !ec && it != end; it.increment(ec)) {
      const fs::path& p = it->path();
      const std::string file = p.filename().string();
      if (p.extension() == ".dat" || file == "plots.gp" || file == "gnuplot.log" ||
          std::find(std::begin(kPngs), std::end(kPngs), file) != std::end(kPngs)) {
        old.push_back(p);
      }
    }
    for (const fs::path& p : old) fs::remove(p, ec);
  }

  std::vector<Run> runs;
  for (std::size_t w = 0; w < o.worlds.size(); ++w) {
    for (const std::string& m : o.methods) {
      for (std::uint64_t s : o.seeds) {
        Run r;
        r.world = w;
        r.method = m;
        r.seed = s;
        r.name = eval::RunName(o.worlds[w].name, m, s);
        r.dir = Path(Path(o.out, "runs"), r.name);
        r.log = Path(r.dir, "log");
        runs.push_back(std::move(r));
      }
    }
  }
  std::fprintf(stderr,
               "glossy eval: %zu run%s (%zu world%s x %zu method%s x %zu seed%s), %d at once, %s\n",
               runs.size(), runs.size() == 1 ? "" : "s", o.worlds.size(),
               o.worlds.size() == 1 ? "" : "s", o.methods.size(), o.methods.size() == 1 ? "" : "s",
               o.seeds.size(), o.seeds.size() == 1 ? "" : "s", o.jobs, o.glossyd.c_str());
  const Clock::time_point t0 = Clock::now();
  int interrupted = FlyAll(o, runs, blocked);  // or a signal between the later steps
  std::vector<eval::RunRow> rows;
  std::vector<std::string> failed;
  double max_s = 0, sum_s = 0;
  std::size_t finished = 0;
  for (const Run& r : runs) {
    if (r.finished && r.reason != "stopped") {
      ++finished;
      sum_s += r.seconds;
      max_s = std::max(max_s, r.seconds);
    }
    if (r.finished && !r.ok && r.reason != "stopped") failed.push_back(r.name);
    eval::RunRow row;
    row.world = o.worlds[r.world].name;
    row.method = r.method;
    row.seed = r.seed;
    row.ok = r.ok;
    row.metrics = r.metrics;
    rows.push_back(std::move(row));
  }
  std::vector<std::string> world_names;
  for (const World& w : o.worlds) world_names.push_back(w.name);
  std::vector<Status> written;
  std::string plots = kNotMade;
  // results.csv and table.md only when every run finished and no signal came before they are
  // written: a partial table would look like a whole one. The checks come between the steps.
  bool tables = false;
  if (interrupted == 0) interrupted = blocked.Pending();
  if (interrupted == 0) {
    const std::string csv = eval::FormatResultsCsv(rows);
    const std::string table = eval::FormatTable(rows, world_names, o.methods);
    interrupted = blocked.Pending();
    if (interrupted == 0) {
      tables = true;
      written.push_back(firmware_app::WriteFileAtomically(Path(o.out, "results.csv"), csv));
      written.push_back(firmware_app::WriteFileAtomically(Path(o.out, "table.md"), table));
      interrupted = blocked.Pending();
      if (interrupted == 0) plots = Plot(o, runs, blocked, interrupted);
    }
  }
  if (interrupted == 0) interrupted = blocked.Pending();  // the last check, before summary.json
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ojson summary = ojson::object();
  summary["runs"] = runs.size();
  summary["ok"] = static_cast<std::size_t>(
      std::count_if(runs.begin(), runs.end(), [](const Run& r) { return r.ok; }));
  summary["failed"] = failed.size();
  summary["failed_runs"] = failed;
  summary["interrupted"] = interrupted == 0 ? ojson(nullptr) : ojson(SignalName(interrupted));
  summary["worlds"] = world_names;
  summary["methods"] = o.methods;
  summary["seeds"] = o.seeds;
  summary["submaps"] = o.submaps.empty() ? ojson(nullptr) : ojson(std::stoull(o.submaps));
  summary["jobs"] = o.jobs;
  summary["glossyd"] = o.glossyd;
  summary["plots"] = plots;
  summary["wall_s"] = std::round(wall_s * 1000) / 1000;
  summary["run_s"] = {
      {"mean",
       finished == 0 ? 0.0 : std::round(sum_s / static_cast<double>(finished) * 1000) / 1000},
      {"max", std::round(max_s * 1000) / 1000}};
  summary["out"] = o.out;
  const std::string line = summary.dump();
  written.push_back(firmware_app::WriteFileAtomically(Path(o.out, "summary.json"), line + "\n"));
  bool write_failed = false;
  for (const Status& s : written) {
    if (!s.ok()) {
      std::fprintf(stderr, "glossy eval: %s\n", s.c_str());
      write_failed = true;
    }
  }
  if (tables) {
    std::fprintf(stderr, "glossy eval: %zu of %zu runs ok in %.1f s; %s, %s, plots %s\n",
                 runs.size() - failed.size(), runs.size(), wall_s,
                 Path(o.out, "results.csv").c_str(), Path(o.out, "table.md").c_str(),
                 plots.c_str());
    if (!failed.empty()) {
      std::fprintf(stderr, "glossy eval: failed runs (in no mean):");
      for (const std::string& f : failed) std::fprintf(stderr, " %s", f.c_str());
      std::fprintf(stderr, "\n");
    }
  }
  if (interrupted != 0) {
    std::fprintf(stderr, "glossy eval: interrupted by %s: %s\n", SignalName(interrupted),
                 tables ? "results.csv and table.md are written (every run finished)"
                        : "no results.csv, table.md or plots (summary.json is written)");
  }
  std::printf("%s\n", line.c_str());
  const bool plots_failed = plots.rfind("failed", 0) == 0;
  return interrupted != 0 || !failed.empty() || write_failed || plots_failed
             ? firmware_app::kExitFailure
             : firmware_app::kExitOk;
}

}  // namespace

int RunEval(int argc, char** argv) {
  try {
    return Eval(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "glossy eval: out of memory (std::bad_alloc)\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "glossy eval: %s\n", e.what());
  }
  return firmware_app::kExitFailure;
}

}  // namespace glossy::tools
