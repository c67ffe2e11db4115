// SPDX-License-Identifier: MIT
#include "firmware_app/mission_run.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "alloc/allocation_counter.hpp"
#include "firmware_app/append_format.hpp"
#include "firmware_app/back_end_thread.hpp"
#include "firmware_app/checkpoint.hpp"
#include "firmware_app/evaluation.hpp"
#include "firmware_app/hal_thread.hpp"
#include "firmware_app/startup.hpp"
#include "firmware_app/status_board.hpp"
#include "geometry/projections.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/from_config.hpp"
#include "hal/replay/command_check.hpp"
#include "hal/replay/recorder.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sim/world.hpp"
#include "hal/sonar_geometry.hpp"
#include "hal/truth.hpp"
#include "mission/pipeline.hpp"
#include "planning/nbv.hpp"
#include "saliency/vocabulary.hpp"
#include "web/status_server.hpp"

namespace glossy::firmware_app {
namespace {

using WallClock = std::chrono::steady_clock;

// Longest wait for a sample before the mission loop looks at its stop flag again.
constexpr std::int64_t kNextTimeoutUs = 100000;

// The submap hand-over from the front end to the back end, as the status names it.
constexpr const char* kSubmapQueueName = "queue.submaps";

// Why a failed back end ended the mission: a capacity it could not do without
// (docs/reliability.md, "Capacities") or any other error.
const char* BackEndEnd(const Status& s) noexcept {
  return s.code() == ErrorCode::kCapacityExceeded ? "capacity_exhausted" : "back_end_error";
}

// The mission's back end (a lambda) as the back-end thread's work.
template <class F>
class BackEndWork final : public BackEndThread::Work {
 public:
  explicit BackEndWork(F& run) noexcept : run_(run) {}
  void RunDue() noexcept override { run_(); }

 private:
  F& run_;
};

// A JSON number: finite values as %.9g, anything else as null.
std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

// `s` as the inside of a JSON string (quotes, backslashes and control characters escaped).
std::string Escaped(std::string_view s) {
  std::string out;
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", u);
      out += b;
    } else {
      out += ch;
    }
  }
  return out;
}

// The q-quantile (nearest rank) of `values`; NaN (null in JSON) when there are none.
double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::min(values.size(), std::max<std::size_t>(rank, 1)) - 1];
}

std::string Xyh(const Eigen::Vector3d& v) {
  std::string out(1, '[');  // not "[" + …: GCC 12 warns -Wrestrict falsely on it
  out += Num(v.x());
  out += ',';
  out += Num(v.y());
  out += ',';
  out += Num(v.z());
  out += ']';
  return out;
}

// The per-scan record of the evaluation (preallocated: the per-scan path allocates nothing).
struct ScanRecord {
  std::int64_t stamp_us = 0;
  std::uint32_t submap = 0;  // the submap the scan went into
  geometry::Pose3 dead_reckoning;
  geometry::Pose3 truth;
  bool has_truth = false;
};

// Writes every event as one JSON line (events.jsonl): deterministic content only.
class EventWriter final : public mission::EventSink {
 public:
  explicit EventWriter(std::string& out) : out_(out) {}
  void OnSubmap(const mission::SubmapEvent& e) override {
    const Eigen::Vector3d xyh = geometry::WorldXYH(e.estimate);
    AppendFormat(out_,
                 "{\"event\":\"submap\",\"submap\":%u,\"stamp_us\":%" PRId64
                 ",\"points\":%u,\"keypoints\":%u,\"descriptors\":%u,\"words\":%u,",
                 e.index, e.base_stamp_us, e.points, e.keypoints, e.descriptors, e.words);
    out_ += "\"s_g\":" + Num(e.glossy_score) + ",\"s_g_min\":" + Num(e.s_g_min) +
            ",\"s_g_max\":" + Num(e.s_g_max) + ",\"chi2\":" + Num(e.chi2) +
            ",\"d_opt\":" + Num(e.d_opt) + ",\"u_r\":" + Num(e.u_r) +
            ",\"estimate_xyh\":" + Xyh(xyh) + ",\"z\":" + Num(e.estimate.t.z()) +
            ",\"dvl_hold_s\":" + Num(e.dvl_hold_s) + ",\"depth_frozen_s\":" + Num(e.depth_frozen_s);
    AppendFormat(out_,
                 ",\"loop_attempts\":%zu,\"loop_accepted\":%zu,\"fused_moved_or_new\":%zu,\"known_"
                 "voxels\":%" PRIu64 ",\"occupied_voxels\":%" PRIu64 "}\n",
                 e.loop_attempts, e.loop_accepted, e.moved_or_new, e.map.known, e.map.occupied);
  }
  void OnLoopAttempt(const mission::LoopAttempt& a) override {
    AppendFormat(out_, "{\"event\":\"loop_closure\",\"query\":%u,\"candidate\":%u,\"accepted\":%s,",
                 a.query, a.candidate, a.accepted ? "true" : "false");
    out_ += "\"reason\":\"" + std::string(mission::LoopRejectionName(a.reason)) + "\"";
    out_ +=
        ",\"predicted_overlap\":" + Num(a.predicted_overlap) +
        ",\"mahalanobis\":" + Num(a.mahalanobis) + ",\"predicted_xyh\":" + Xyh(a.predicted_xyh) +
        ",\"measured_xyh\":" + Xyh(a.measured_xyh) + ",\"gamma_diag\":" +
        Xyh(Eigen::Vector3d(a.covariance(0, 0), a.covariance(1, 1), a.covariance(2, 2))) +
        ",\"rmse_m\":" + Num(a.rmse_m) + ",\"inlier_ratio\":" + Num(a.inlier_ratio) +
        ",\"degeneracy\":" + Num(a.degeneracy) + ",\"degeneracy_xyh\":" + Num(a.degeneracy_xyh) +
        ",\"consistency_chi2\":" + Num(a.consistency_chi2) + ",\"drift_u\":[" +
        Num(a.drift_u_candidate) + "," + Num(a.drift_u_query) + "]";
    AppendFormat(out_, ",\"inliers\":%zu,\"iterations\":%d,\"converged\":%s,\"partial\":%s}\n",
                 a.inliers, a.iterations, a.converged ? "true" : "false",
                 a.partial ? "true" : "false");
    if (a.accepted) accepted_.push_back(a);
  }
  void OnDecision(const policy::Decision& d) override {
    AppendFormat(out_,
                 "{\"event\":\"decision\",\"at_submap\":%u,\"action\":\"%s\",\"reason\":\"%.*s\",",
                 d.at_submap, std::string(policy::ActionName(d.action)).c_str(),
                 static_cast<int>(d.reason.size()), d.reason.data());
    out_ += "\"u_r\":" + Num(d.u_r) + ",\"triggered\":" + (d.triggered ? "true" : "false") +
            ",\"continuing\":" + (d.continuing ? "true" : "false") +
            ",\"nbv_value\":" + Num(d.nbv_value);
    AppendFormat(out_, ",\"behind\":%u,\"ended\":%d,\"ended_reason\":\"%.*s\"", d.behind, d.ended,
                 static_cast<int>(d.ended_reason.size()), d.ended_reason.data());
    AppendFormat(out_, ",\"chosen\":%d,\"path_poses\":%zu,\"candidates\":[", d.chosen,
                 d.path.size());
    for (std::size_t i = 0; i < d.candidate_count; ++i) {
      const policy::CandidateTerms& c = d.candidates[i];
      if (i > 0) out_ += ',';
      AppendFormat(out_, "{\"submap\":%u,\"reachable\":%s,", c.submap,
                   c.reachable ? "true" : "false");
      out_ += "\"s_g\":" + Num(c.glossy_score) + ",\"path_length_m\":" + Num(c.path_length_m) +
              ",\"u_k_raw\":" + Num(c.u_k_raw) + ",\"u_k\":" + Num(c.u_k) +
              ",\"gain_raw\":" + Num(c.gain_raw) + ",\"gain_k\":" + Num(c.gain_k) +
              ",\"p_k\":" + Num(c.p_k) + ",\"chosen\":" + (c.chosen ? "true" : "false") + "}";
    }
    out_ += "]}\n";
  }
  [[nodiscard]] const std::vector<mission::LoopAttempt>& Accepted() const { return accepted_; }

 private:
  std::string& out_;
  std::vector<mission::LoopAttempt> accepted_;
};

// graph.g2o: the submap base poses as VERTEX_SE3:QUAT and the factors of Eq. 3 with the tags of
// docs/mission-outputs.md (XYH and ZPR factors are not g2o's own edge types).
std::string FormatGraph(const slam::PoseGraph& g) {
  std::string out;
  for (std::uint32_t v = 0; v < g.num_variables(); ++v) {
    const geometry::Pose3& x = g.value(v);
    const Eigen::Quaterniond q(x.R);
    out += "VERTEX_SE3:QUAT " + std::to_string(v) + ' ' + Num(x.t.x()) + ' ' + Num(x.t.y()) + ' ' +
           Num(x.t.z()) + ' ' + Num(q.x()) + ' ' + Num(q.y()) + ' ' + Num(q.z()) + ' ' +
           Num(q.w()) + '\n';
  }
  for (const slam::Factor& f : g.factors()) {
    const int dim = f.dim();
    const slam::Mat6 info = f.sqrt_information.transpose() * f.sqrt_information;
    std::string tag;
    switch (f.type) {
      case slam::FactorType::kPrior:
        tag = "PRIOR_SE3 " + std::to_string(f.a);
        break;
      case slam::FactorType::kBetween:
        tag = "EDGE_SE3:QUAT " + std::to_string(f.a) + ' ' + std::to_string(f.b);
        break;
      case slam::FactorType::kOdometryXYH:
        tag = "EDGE_XYH_ODOMETRY " + std::to_string(f.a) + ' ' + std::to_string(f.b);
        break;
      case slam::FactorType::kAbsoluteZPR:
        tag = "EDGE_ZPR " + std::to_string(f.a);
        break;
      case slam::FactorType::kLoopXYH:
        tag = "EDGE_XYH_LOOP " + std::to_string(f.a) + ' ' + std::to_string(f.b);
        break;
    }
    out += tag;
    if (dim == 6) {
      const Eigen::Quaterniond q(f.measured_pose.R);
      const Eigen::Vector3d& t = f.measured_pose.t;
      for (double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}) out += ' ' + Num(v);
    } else {
      for (int i = 0; i < 3; ++i) out += ' ' + Num(f.measured[i]);
    }
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) out += ' ' + Num(info(i, j));
    out += '\n';
  }
  return out;
}

std::string Path(const std::string& dir, const char* name) {
  return (std::filesystem::path(dir) / name).string();
}

// Ground truth to the evaluation and, when recording, to the log.
class TruthTee final : public hal::TruthSink {
 public:
  TruthTee(hal::TruthSink& a, hal::TruthSink* b) : a_(a), b_(b) {}
  void OnTruePose(const hal::TruePose& p) override {
    a_.OnTruePose(p);
    if (b_ != nullptr) b_->OnTruePose(p);
  }
  void OnTrueScan(const hal::TrueScan& s) override {
    a_.OnTrueScan(s);
    if (b_ != nullptr) b_->OnTrueScan(s);
  }

 private:
  hal::TruthSink& a_;
  hal::TruthSink* b_;
};

// What the mission's state is at the end of a back end, for checkpoints: every base pose, the
// factors, U_r and the map.
std::uint64_t StateDigest(const mission::Pipeline& p) {
  Digest d;
  d.Add(static_cast<std::uint64_t>(p.Estimated()));
  const slam::PoseGraph& g = p.Graph();
  d.Add(static_cast<std::uint64_t>(g.num_variables()));
  d.Add(static_cast<std::uint64_t>(g.factors().size()));
  for (std::uint32_t v = 0; v < g.num_variables(); ++v) {
    const geometry::Pose3& x = g.value(v);
    for (int i = 0; i < 3; ++i) d.Add(x.t[i]);
    for (int i = 0; i < 9; ++i) d.Add(x.R.data()[i]);
  }
  d.Add(p.LastUr());
  d.Add(p.Map().Counts().known);
  d.Add(p.Map().Counts().occupied);
  d.Add(static_cast<std::uint64_t>(p.Loops().Stats().accepted));
  return d.Value();
}

}  // namespace

std::uint64_t MissionConfigHash(const config::Config& c) {
  // What cannot change a lockstep mission's decisions is left out: the backend's own fields, the
  // status server, the memory budget, the queues' depths and the silence timeout.
  config::Config m = c;
  const config::Config defaults;
  m.hal.backend = defaults.hal.backend;
  m.hal.replay_file = defaults.hal.replay_file;
  m.hal.replay_speed = defaults.hal.replay_speed;
  m.web = defaults.web;
  m.memory = defaults.memory;
  m.queues = defaults.queues;
  m.mission.silence_timeout_s = defaults.mission.silence_timeout_s;
  return config::ConfigHash(m);
}

int RunMission(const config::Config& c, alloc::MemoryPlan& plan, const MissionRunOptions& options,
               const volatile std::sig_atomic_t& stop) {
  const auto wall0 = WallClock::now();
  auto fail = [](const std::string& what) {
    std::fprintf(stderr, "glossyd: %s\n", what.c_str());
    return kExitFailure;
  };
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) return fail("cannot create --out " + options.out_dir + ": " + ec.message());
  // The mission's configuration goes next to its checkpoints, with its files' paths made
  // absolute so that `glossyd --resume DIR` finds them from any working directory.
  config::Config recorded = c;
  for (std::string* f : {&recorded.hal.world_file, &recorded.hal.replay_file,
                         &recorded.hal.dds_config_file, &recorded.features.vocabulary_file}) {
    if (!f->empty()) *f = std::filesystem::absolute(*f, ec).lexically_normal().string();
  }
  const std::uint64_t full_hash = config::ConfigHash(recorded);
  const std::string checkpoint_path = Path(options.out_dir, "checkpoint.bin");
  if (options.resume) {
    const Checkpoint& k = *options.resume;
    if (k.config_hash != full_hash) {
      return fail(Path(options.out_dir, "config.json") +
                  " is not the configuration the checkpoint was written with (it was changed "
                  "since, or this build reads it differently)");
    }
    if ((k.flags & kCheckpointDropped) != 0) {
      return fail(checkpoint_path +
                  ": the mission's queues had dropped samples, so it cannot be flown again the "
                  "same way");
    }
    if (k.backend == static_cast<std::uint32_t>(config::HalBackend::kDds)) {
      return fail(checkpoint_path +
                  ": a mission over DDS cannot be flown again (its vehicle "
                  "went on); only simulator and replay missions resume");
    }
    if (k.backend == static_cast<std::uint32_t>(config::HalBackend::kSim) &&
        k.pace == static_cast<std::uint32_t>(HalPace::kPaced)) {
      return fail(checkpoint_path +
                  ": the simulator was paced (--time-scale), so its mission "
                  "cannot be flown again the same way; only lockstep simulator missions and "
                  "replays resume");
    }
  } else {
    // A checkpoint of an earlier mission in DIR is not this one's.
    std::filesystem::remove(checkpoint_path, ec);
    if (Status s = WriteFileAtomically(Path(options.out_dir, "config.json"),
                                       config::ToJsonString(recorded) + "\n");
        !s.ok()) {
      return fail(s.c_str());
    }
  }

  hal::sim::World world;
  if (Status s = hal::sim::LoadWorld(c.hal.world_file, world); !s.ok()) return fail(s.c_str());
  // The map and the planner stay within the map volume: a world that reaches beyond it is
  // explored only within it (docs/reliability.md, "Long missions").
  for (int a = 0; a < 3; ++a) {
    if (world.bounds_min[a] < c.map.volume_min_m[a] - 1e-9 ||
        world.bounds_max[a] > c.map.volume_max_m[a] + 1e-9) {
      std::fprintf(stderr,
                   "glossyd: warning: %s reaches beyond the map volume ([%g, %g, %g] to "
                   "[%g, %g, %g] against map.volume_min_m [%g, %g, %g], map.volume_max_m "
                   "[%g, %g, %g]): only the volume is mapped and explored\n",
                   c.hal.world_file.c_str(), world.bounds_min.x(), world.bounds_min.y(),
                   world.bounds_min.z(), world.bounds_max.x(), world.bounds_max.y(),
                   world.bounds_max.z(), c.map.volume_min_m[0], c.map.volume_min_m[1],
                   c.map.volume_min_m[2], c.map.volume_max_m[0], c.map.volume_max_m[1],
                   c.map.volume_max_m[2]);
      break;
    }
  }
  Result<saliency::Vocabulary> vocabulary = saliency::Vocabulary::Load(c.features.vocabulary_file);
  if (!vocabulary.ok()) {
    return fail("features.vocabulary_file: " + std::string(vocabulary.status().c_str()));
  }
  mission::PipelineOptions po = mission::PipelineOptionsFromConfig(c, world.start_position);
  // The planner keeps the vehicle in the world's water column (and the configuration's limits).
  const hal::sim::WaterColumnExtent water = hal::sim::WaterColumn(world);
  if (Status s = planning::ClampDepth(po.nbv, water.surface_z_m, water.floor_z_m,
                                      c.planner.depth_margin_m, c.planner.vehicle_box_m[2]);
      !s.ok()) {
    return fail(c.hal.world_file + ": " + s.c_str());
  }
  mission::Pipeline pipeline;
  if (Status s = pipeline.Init(po, plan, *vocabulary); !s.ok()) {
    return fail("refusing to start: " + std::string(s.c_str()));
  }
  // The vehicle side: the simulator, a recorded log replayed, or the vehicle over DDS. Ground
  // truth (the simulator's, or the log's when it has any) goes to the evaluation only, and to
  // the recorder.
  const bool replaying = c.hal.backend == config::HalBackend::kReplay;
  const bool live = c.hal.backend == config::HalBackend::kDds;
  const std::uint64_t config_hash = MissionConfigHash(c);
  hal::replay::Recorder recorder;
  const bool recording = !options.record_log.empty();
  if (recording) {
    const hal::replay::LogHeader header{hal::replay::kVersion, config_hash,
                                        replaying ? hal::replay::LogSource::kReplay
                                        : live    ? hal::replay::LogSource::kDds
                                                  : hal::replay::LogSource::kSim};
    if (Status s = recorder.Open(options.record_log, header); !s.ok()) {
      return fail("--record: " + std::string(s.c_str()));
    }
  }
  std::unique_ptr<hal::sim::SimHal> sim;
  std::unique_ptr<hal::replay::ReplayHal> replay;
  std::unique_ptr<hal::dds::DdsHal> dds;
  hal::replay::CommandCheck command_check;
  bool config_matches_log = true;
  if (replaying) {
    hal::replay::ReplayOptions ro;
    ro.validation = hal::ValidationFromConfig(c);
    replay = std::make_unique<hal::replay::ReplayHal>(ro);
    if (Status s = replay->Open(c.hal.replay_file); !s.ok()) return fail(s.c_str());
    if (Status s = command_check.Open(c.hal.replay_file); !s.ok()) return fail(s.c_str());
    const std::uint64_t logged = replay->Reader().Header().config_hash;
    config_matches_log = logged == config_hash;
    if (!config_matches_log) {
      std::fprintf(stderr,
                   "glossyd: warning: %s was recorded with configuration %016" PRIx64
                   ", this replay's is %016" PRIx64
                   ": its decisions may differ (give the recording's --config, --set, --world, "
                   "--seed, --method and --submaps)\n",
                   c.hal.replay_file.c_str(), logged, config_hash);
    }
  } else if (live) {
    // The vehicle is another process (glossy sim --dds, or the HAUV's bridge) on the loopback
    // configuration; its stream buffers are the plan's hal.dds line.
    dds = std::make_unique<hal::dds::DdsHal>(hal::dds::DdsOptionsFromConfig(c));
    alloc::Arena* arena = plan.Get("hal.dds");
    if (arena == nullptr) return fail("refusing to start: the memory plan has no hal.dds line");
    if (Status s = dds->Open(*arena); !s.ok()) return fail(s.c_str());
  } else {
    sim = std::make_unique<hal::sim::SimHal>(world, hal::sim::SimOptionsFromConfig(c));
  }
  hal::SensorSource& sensors = replaying ? static_cast<hal::SensorSource&>(*replay)
                               : live    ? static_cast<hal::SensorSource&>(*dds)
                                         : *sim;
  hal::CommandSink& commands = replaying ? static_cast<hal::CommandSink&>(*replay)
                               : live    ? static_cast<hal::CommandSink&>(*dds)
                                         : *sim;
  if (recording) {
    sensors.SetObserver(&recorder);
    commands.SetObserver(&recorder);
  }
  // The HAL thread drives the backend from here on (docs/runtime.md); its ground truth goes to
  // the HAL thread's truth queue and, when recording, to the log.
  const double time_scale = options.time_scale > 0 ? options.time_scale : 1.0;
  // A vehicle link delivers at its own pace (--time-scale then only says how fast the vehicle
  // runs, for the back end's deadline).
  const HalPace pace = !options.threads         ? HalPace::kInline
                       : live                   ? HalPace::kLive
                       : options.time_scale > 0 ? HalPace::kPaced
                                                : HalPace::kLockstep;
  HalThread hal_thread;
  if (Status s =
          hal_thread.Init(HalThreadOptionsFromConfig(c, pace, live ? 0.0 : options.time_scale),
                          plan, sensors, commands, recording ? &recorder : nullptr);
      !s.ok()) {
    return fail("refusing to start: " + std::string(s.c_str()));
  }
  TruthTee truth_tee(hal_thread, recording ? &recorder : nullptr);
  if (replaying) {
    replay->SetTruthSink(&truth_tee);
  } else if (sim) {
    sim->SetTruthSink(&truth_tee);
  }
  const std::string backend_name(config::HalBackendName(c.hal.backend));
  // Queues a command for the HAL thread (a full queue refuses it, counted). A replay compares
  // it with the log's next command when it will reach the backend, as only those are logged.
  std::uint32_t commands_sent = 0;
  Digest commands_digest;  // every command the mission sent, for the checkpoints
  auto send = [&](const hal::Trajectory& command) noexcept {
    ++commands_sent;
    commands_digest.Add(static_cast<std::uint64_t>(command.id));
    commands_digest.Add(static_cast<std::uint64_t>(command.stamp_us));
    commands_digest.Add(static_cast<std::uint64_t>(command.count));
    for (std::uint16_t i = 0; i < command.count && i < hal::kMaxWaypoints; ++i) {
      const hal::Waypoint& w = command.waypoints[i];
      for (const double v : {w.x_m, w.y_m, w.z_m, w.yaw_rad, w.speed_mps}) commands_digest.Add(v);
    }
    if (hal_thread.Send(command) && replaying && hal::CheckTrajectory(command).ok()) {
      command_check.Compare(command);
    }
  };

  // Evaluation storage, reserved now: a mission takes at most mission.submaps submaps of
  // scans_per_submap scans (plus the one being filled when it ends). It is not part of the
  // onboard plan, but it may not exceed the budget either.
  const std::size_t max_scans = (c.mission.submaps + 1) * c.capacities.scans_per_submap;
  const double evaluation_bytes =
      static_cast<double>(max_scans) *
      (sizeof(ScanRecord) + hal::kMaxBeams * sizeof(Eigen::Vector3f) + 2 * sizeof(StampedPose));
  if (evaluation_bytes > static_cast<double>(c.memory.budget_bytes)) {
    return fail("refusing to start: the evaluation of " + std::to_string(max_scans) +
                " scans (mission.submaps x capacities.scans_per_submap) needs " +
                std::to_string(static_cast<std::uint64_t>(evaluation_bytes)) +
                " bytes, more than memory.budget_bytes");
  }
  std::vector<ScanRecord> scans;
  scans.reserve(max_scans);
  std::vector<Eigen::Vector3f> truth_cloud;
  truth_cloud.reserve(max_scans * hal::kMaxBeams);
  std::vector<double> scan_ms_by_submap(c.mission.submaps + 1, 0.0);
  std::vector<std::uint32_t> scans_by_submap(c.mission.submaps + 1, 0);
  std::string events;
  events.reserve(1 << 20);
  EventWriter writer(events);
  pipeline.SetEventSink(&writer);
  struct Collision {
    std::int64_t stamp_us;
    hal::PoseXyzRpy where;
  };
  std::vector<Collision> collision_list;
  collision_list.reserve(64);
  std::vector<double> u_r_history;
  u_r_history.reserve(c.mission.submaps + 1);
  // With a vehicle link: from a sonar scan's stamp (the vehicle's CLOCK_MONOTONIC, shared by the
  // machine's processes) to its scan being in the submap, per scan.
  // Only at the vehicle's real time: faster, its stamps run ahead of the clock.
  const bool measure_latency = live && (options.time_scale == 0 || options.time_scale == 1);
  std::vector<double> latency_ms;
  latency_ms.reserve(measure_latency ? max_scans : 0);
  const hal::SteadyClock steady;

  // The status the server shows (published after each back end and every few scans).
  Result<StatusBoard*> made_board = MakeStatusBoard(plan);
  if (!made_board.ok())
    return fail("refusing to start: " + std::string(made_board.status().c_str()));
  StatusBoard& board = *made_board.value();
  web::StatusServer server;
  if (c.web.enabled) {
    const web::ServerOptions wo = web::ServerOptionsFromConfig(c);
    if (Status s = server.Start(wo, plan, board.Sources()); !s.ok()) {
      return fail("refusing to start: " + std::string(s.c_str()) + " (web.bind_address, web.port)");
    }
    const bool v6 = wo.bind_address.find(':') != std::string::npos;
    std::fprintf(stderr, "glossyd: status at http://%s%s%s:%u/\n", v6 ? "[" : "",
                 wo.bind_address.c_str(), v6 ? "]" : "", unsigned{server.Port()});
  }
  // The back end's deadline: a submap's duration at the sonar rate (paced: in wall-clock time).
  const double deadline_s =
      static_cast<double>(c.capacities.scans_per_submap) / c.hal.sonar.rate_hz / time_scale;
  // The back end's figures: written by the back-end thread, read once it has stopped.
  double back_end_last_s = 0, back_end_max_s = 0;
  std::uint64_t deadline_overruns = 0;
  bool resume_failed = false, resume_met = false;
  std::uint64_t checkpoint_failures = 0;
  // Set by the back end when it ends the mission (a static text: the end reason).
  std::atomic<const char*> back_end_end{nullptr};
  std::atomic<std::uint64_t> status_version{0};  // both ends publish
  std::string end_reason = "submaps";
  bool ended = false;
  std::int64_t first_stamp = 0, last_stamp = 0;
  hal::VehicleStatus vehicle{};  // the vehicle's latest status report
  // After a back end: the heap bounds' use, the history and the top view (part of the back
  // end's time).
  auto fill_back_end_status = [&]() noexcept {
    pipeline.RecordHeapUse(plan);
    pipeline.FillHistory(board.history_draft);
    pipeline.FillTopView(board.top_view_draft);
  };
  // Back end: its part of the snapshot (for the front end to take), the history and the top
  // view. Never waits for the front end or a reader.
  auto publish_back_end = [&]() noexcept {
    status::Snapshot& st = board.back_end_draft;
    pipeline.FillSnapshot(st);
    st.mission.hal_backend.Set(backend_name);
    st.mission.target_submaps = static_cast<std::uint32_t>(c.mission.submaps);
    st.mission.deadline_s = deadline_s;
    st.mission.back_end_last_s = back_end_last_s;
    st.mission.back_end_max_s = back_end_max_s;
    st.mission.deadline_overruns = deadline_overruns;
    FillMemory(plan, st);
    const std::uint64_t v = status_version.fetch_add(1, std::memory_order_relaxed) + 1;
    st.version = v;
    board.back_end.Publish(st);
    board.history_draft.version = v;
    board.history.Publish(board.history_draft);
    board.top_view_draft.version = v;
    board.top_view.Publish(board.top_view_draft);
  };
  // Front end: the snapshot the server shows, the back end's latest part (taken when it has
  // published a new one) with what moves with every scan (progress, sensor health, queues).
  // Allocates nothing (it runs on the per-scan path every few scans).
  std::uint64_t back_end_taken = 0;
  const std::array<double, hal::kStreamCount> silent_after =
      SilentAfter(hal::SensorPeriodsFromConfig(c));
  auto publish = [&]() noexcept {
    status::Snapshot& st = board.snapshot_draft;
    const std::uint64_t n = board.back_end.publishes();
    if (n != back_end_taken) {
      // A copy that kept overlapping the back end's publishes may be partial: not published.
      if (!board.back_end.TryRead(st)) return;
      back_end_taken = n;
    }
    pipeline.FillProgress(st);
    st.heap_allocations_after_seal = alloc::PostSealAllocations();
    if (ended) {
      st.mission.mode = status::Mode::kDone;
      st.mission.end_reason.Set(end_reason);
    }
    const std::size_t hal_queues = hal_thread.QueueCount();
    st.queue_count = static_cast<std::uint32_t>(hal_queues + 1);
    for (std::size_t i = 0; i < hal_queues; ++i) {
      st.queues[i].name.Set(HalThread::QueueName(i));
      st.queues[i].stats = hal_thread.QueueStats(i);
    }
    st.queues[hal_queues].name.Set(kSubmapQueueName);
    st.queues[hal_queues].stats = pipeline.SubmapQueue();
    FillStreams(hal_thread.StreamStats(), last_stamp, st);
    FillFrontEndFaults(pipeline.Navigation(), pipeline.BlankScans(), pipeline.BlankScansInRow(),
                       last_stamp, silent_after, st);
    st.version = status_version.fetch_add(1, std::memory_order_relaxed) + 1;
    board.snapshot.Publish(st);
  };
  fill_back_end_status();
  publish_back_end();
  publish();

  // The back end (docs/runtime.md): the first plan, then every closed submap with its
  // status, command, checkpoint and progress line. It runs on its own thread unless
  // --single-thread; the front end waits for it after every submap in lockstep.
  std::vector<double> back_end_s;  // wall-clock time of each back end
  back_end_s.reserve(c.mission.submaps + 1);
  std::vector<std::size_t> rss_bytes;  // resident memory after each back end
  rss_bytes.reserve(c.mission.submaps + 1);
  BackEndThread back_end_thread;
  auto run_back_end = [&]() noexcept {
    while (!back_end_thread.Stopping() && back_end_end.load(std::memory_order_relaxed) == nullptr) {
      if (pipeline.StartPending()) {
        Result<mission::BackEndResult> b = pipeline.Start();
        if (!b.ok()) {
          std::fprintf(stderr, "glossyd: the first plan failed: %s (ending the mission)\n",
                       b.status().c_str());
          back_end_end.store(BackEndEnd(b.status()), std::memory_order_release);
          return;
        }
        if (b->send) send(b->command);
        continue;
      }
      if (pipeline.Backlog() == 0) return;
      const std::uint32_t index = pipeline.Processed();
      const mission::SubmapRecord& record = pipeline.Records()[index];
      const auto back_end0 = WallClock::now();
      Result<mission::BackEndResult> b = pipeline.RunBackEnd();
      fill_back_end_status();
      back_end_last_s = std::chrono::duration<double>(WallClock::now() - back_end0).count();
      back_end_max_s = std::max(back_end_max_s, back_end_last_s);
      if (back_end_s.size() < back_end_s.capacity()) back_end_s.push_back(back_end_last_s);
      if (rss_bytes.size() < rss_bytes.capacity()) rss_bytes.push_back(ResidentBytes());
      if (back_end_last_s > deadline_s) ++deadline_overruns;
      publish_back_end();
      if (!b.ok()) {
        std::fprintf(stderr, "glossyd: back end failed at submap %u: %s (ending the mission)\n",
                     index + 1, b.status().c_str());
        back_end_end.store(BackEndEnd(b.status()), std::memory_order_release);
        return;
      }
      u_r_history.push_back(pipeline.LastUr());
      if (b->send) send(b->command);
      {
        // The checkpoint of this submap (docs/runtime.md); resuming, first the one to meet.
        Checkpoint k;
        k.config_hash = full_hash;
        k.backend = static_cast<std::uint32_t>(c.hal.backend);
        k.pace = static_cast<std::uint32_t>(hal_thread.Pace());
        k.submaps = index + 1;
        k.samples = record.samples;
        k.commands = commands_sent;
        Digest state;
        state.Add(StateDigest(pipeline));
        state.Add(commands_digest.Value());
        k.digest = state.Value();
        std::uint64_t dropped = 0;
        for (std::size_t q = 0; q < hal::kStreamCount; ++q)
          dropped += hal_thread.QueueStats(q).overflows;
        if (dropped > 0) k.flags |= kCheckpointDropped;
        if (options.resume && !resume_met && k.submaps == options.resume->submaps) {
          const Checkpoint& want = *options.resume;
          if (k.samples != want.samples || k.commands != want.commands || k.digest != want.digest) {
            std::fprintf(stderr,
                         "glossyd: resume: the mission flown again differs from %s at submap %u "
                         "(samples %llu/%llu, commands %u/%u, state digest %016llx/%016llx): the "
                         "world, the log or the build changed (ending the mission)\n",
                         checkpoint_path.c_str(), k.submaps,
                         static_cast<unsigned long long>(k.samples),
                         static_cast<unsigned long long>(want.samples), k.commands, want.commands,
                         static_cast<unsigned long long>(k.digest),
                         static_cast<unsigned long long>(want.digest));
            resume_failed = true;
            back_end_end.store("resume_mismatch", std::memory_order_release);
            return;
          }
          std::fprintf(stderr,
                       "glossyd: resume: submaps 1-%u flown again match the checkpoint (state "
                       "digest %016llx); going on\n",
                       k.submaps, static_cast<unsigned long long>(k.digest));
          resume_met = true;
        }
        // Resuming, the checkpoint stays the killed mission's until the mission meets it.
        const std::array<std::byte, kCheckpointBytes> bytes = EncodeCheckpoint(k);
        if (!options.resume || resume_met) {
          if (Status s = WriteFileAtomically(
                  checkpoint_path,
                  std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
              !s.ok()) {
            std::fprintf(stderr, "glossyd: checkpoint: %s\n", s.c_str());
            ++checkpoint_failures;
          }
        }
      }
      if (options.progress) {
        const double wall = std::chrono::duration<double>(WallClock::now() - wall0).count();
        std::fprintf(stderr,
                     "glossyd: submap %u/%llu U_r %.3f mode %s loop closures %llu/%llu elapsed "
                     "%.1f s (sim %.0f s)\n",
                     index + 1, static_cast<unsigned long long>(c.mission.submaps),
                     pipeline.LastUr(), std::string(policy::ActionName(b->action)).c_str(),
                     static_cast<unsigned long long>(pipeline.Loops().Stats().accepted),
                     static_cast<unsigned long long>(pipeline.Loops().Stats().attempted), wall,
                     static_cast<double>(record.close_stamp_us - first_stamp) * 1e-6);
      }
      if (b->action == policy::Action::kComplete) {
        back_end_end.store("exploration_complete", std::memory_order_release);
        return;
      }
    }
  };
  BackEndWork back_end_work(run_back_end);
  // The threads are made now (they allocate), before the plan is sealed.
  if (Status s = back_end_thread.Start(back_end_work, pace != HalPace::kInline); !s.ok())
    return fail(s.c_str());
  if (Status s = hal_thread.Start(); !s.ok()) return fail(s.c_str());
  // Whatever way this function is left, the threads stop before what they call is destroyed:
  // the back end first (it sends commands through the HAL thread).
  struct StopOnExit {
    BackEndThread& back_end;
    HalThread& hal;
    ~StopOnExit() {
      back_end.Stop();
      hal.Stop();
    }
  } stop_threads{back_end_thread, hal_thread};
  plan.Seal();
  // Lockstep: the front end waits for the back end after each submap (bit-for-bit the inline
  // mission); paced and live, it goes on with the scans while the back end works.
  const bool wait_for_back_end = pace == HalPace::kInline || pace == HalPace::kLockstep;
  std::uint64_t per_scan_allocations = 0, truth_mismatches = 0;
  const std::int64_t max_sim_us = static_cast<std::int64_t>(c.mission.max_duration_s * 1e6);
  bool start_posted = false;
  std::uint64_t samples = 0, scans_seen = 0;
  WallClock::time_point last_sample_wall = WallClock::now();
  hal::SensorSample sample;
  hal::TrueScan true_scan;
  hal::PoseXyzRpy true_vehicle{};  // at the latest scan (evaluation only)
  // The mission has ended but the back end is still at work (paced, live): the HAL's samples
  // are taken and left (the submaps are done), so that no queue counts them as dropped.
  std::uint64_t samples_after_end = 0;
  auto finish_back_end = [&]() noexcept {
    while (!back_end_thread.Idle() && stop == 0) {
      const hal::NextResult r = hal_thread.Next(sample, kNextTimeoutUs / 10);
      if (r.outcome == hal::NextOutcome::kTimeout) continue;
      if (r.outcome != hal::NextOutcome::kSample) break;
      ++samples_after_end;
      if (const auto* scan = std::get_if<hal::SonarScan>(&sample))
        (void)hal_thread.TrueScanOf(*scan, true_scan);
    }
    if (stop != 0) back_end_thread.Stop();  // a signal: the current submap only
    back_end_thread.WaitIdle();
  };
  for (;;) {
    // The back end's end first: a signal that comes with it does not hide it.
    if (const char* e = back_end_end.load(std::memory_order_acquire)) {
      end_reason = e;
      break;
    }
    if (pipeline.Submaps() >= c.mission.submaps) {
      // The last submap is closed: the back end finishes it (and any waiting), then the end.
      finish_back_end();
      if (const char* e = back_end_end.load(std::memory_order_acquire)) end_reason = e;
      break;
    }
    if (stop != 0) {
      end_reason = "signal";
      break;
    }
    if (samples > 0 && last_stamp - first_stamp > max_sim_us) {
      finish_back_end();  // the submaps closed so far are processed
      end_reason = "max_duration";
      if (const char* e = back_end_end.load(std::memory_order_acquire)) end_reason = e;
      break;
    }
    bool closed = false;
    std::int64_t stamp = 0;
    {
      // The per-scan path: the front end and the evaluation record (the HAL thread counts its
      // own allocations, and the back-end thread's are its own).
      const alloc::ScopedAllocationCounter count;
      const std::uint64_t hal_allocations0 = hal_thread.Allocations();
      const hal::NextResult r = hal_thread.Next(sample, kNextTimeoutUs);
      if (r.outcome == hal::NextOutcome::kTimeout) {
        // To look at the stop flag; a vehicle that stays silent ends the mission.
        const double silent_s =
            std::chrono::duration<double>(WallClock::now() - last_sample_wall).count();
        if (live && silent_s >= c.mission.silence_timeout_s) {
          std::fprintf(
              stderr,
              "glossyd: no sample from the vehicle for %.1f s (mission.silence_timeout_s): "
              "ending the mission\n",
              silent_s);
          end_reason = "sensors_silent";
          break;
        }
        continue;
      }
      last_sample_wall = WallClock::now();
      if (r.outcome == hal::NextOutcome::kError) {
        std::fprintf(stderr, "glossyd: %s (ending the mission)\n", r.status.c_str());
        end_reason = "log_error";
        break;
      }
      if (r.outcome != hal::NextOutcome::kSample) {
        // The log or the simulation ended: the back end finishes what is closed.
        back_end_thread.WaitIdle();
        end_reason = "end_of_stream";
        if (const char* e = back_end_end.load(std::memory_order_acquire)) end_reason = e;
        break;
      }
      const auto* scan = std::get_if<hal::SonarScan>(&sample);
      const bool is_scan = scan != nullptr;
      stamp = hal::StampOf(sample);
      last_stamp = stamp;
      if (samples == 0) first_stamp = stamp;
      if (const auto* status = std::get_if<hal::VehicleStatus>(&sample)) vehicle = *status;
      const bool has_truth = is_scan && hal_thread.TrueScanOf(*scan, true_scan);
      if (has_truth) true_vehicle = true_scan.vehicle;
      ++samples;
      const std::uint32_t submap = pipeline.Submaps();
      const std::uint64_t taken = pipeline.ScansTaken();
      const auto t0 = WallClock::now();
      closed = pipeline.OnSample(sample);
      // Only scans that went into a submap are evaluated (not those before dead reckoning was
      // ready, nor those refused while the back end was behind).
      const bool mapped = pipeline.ScansTaken() > taken;
      if (is_scan && measure_latency && latency_ms.size() < latency_ms.capacity()) {
        latency_ms.push_back(static_cast<double>(steady.NowUs() - scan->stamp_us) * 1e-3);
      }
      if (mapped && submap < scan_ms_by_submap.size()) {
        scan_ms_by_submap[submap] +=
            std::chrono::duration<double, std::milli>(WallClock::now() - t0).count();
        ++scans_by_submap[submap];
      }
      if (mapped && scans.size() < scans.capacity()) {
        ScanRecord rec;
        rec.stamp_us = scan->stamp_us;
        rec.submap = submap;
        rec.dead_reckoning = pipeline.DeadReckoningAt(scan->stamp_us);
        if (has_truth) {
          const hal::TrueScan& ts = true_scan;
          rec.truth = hal::ToPose3(ts.vehicle);
          rec.has_truth = true;
          for (std::size_t b = 0; b < ts.beam_count && truth_cloud.size() < truth_cloud.capacity();
               ++b) {
            if (ts.hit[b] == 0) continue;
            truth_cloud.emplace_back(ts.point_m[3 * b], ts.point_m[3 * b + 1],
                                     ts.point_m[3 * b + 2]);
          }
        } else {
          ++truth_mismatches;
        }
        scans.push_back(rec);
      }
      // The status: every few scans, and as soon as the back end has published.
      if ((is_scan && ++scans_seen % 10 == 0) || board.back_end.publishes() != back_end_taken)
        publish();
      // Inline, the backend ran on this thread: its allocations are the HAL's, counted there.
      per_scan_allocations +=
          count.allocations() -
          (pace == HalPace::kInline ? hal_thread.Allocations() - hal_allocations0 : 0);
    }
    if (vehicle.collisions > collision_list.size() &&
        collision_list.size() < collision_list.capacity()) {
      collision_list.push_back({stamp, true_vehicle});  // evaluation only: the truth
    }
    const bool start_due = !start_posted && pipeline.StartPending();
    if (!closed && !start_due) continue;
    start_posted = true;
    back_end_thread.Post();  // inline: the back end runs here and now
    if (wait_for_back_end) back_end_thread.WaitIdle();
    if (wait_for_back_end && board.back_end.publishes() != back_end_taken) publish();
  }
  back_end_thread.Stop();  // its current submap finishes; the ones waiting are not processed
  hal_thread.Stop();       // the backend is this thread's again; queued commands are sent
  if (options.resume && !resume_met && !resume_failed) {
    std::fprintf(stderr,
                 "glossyd: resume: the mission flown again ended (%s) at submap %u, before the "
                 "checkpoint's submap %u in %s: the world, the log or the build changed\n",
                 end_reason.c_str(), pipeline.Submaps(), options.resume->submaps,
                 checkpoint_path.c_str());
    resume_failed = true;
  }
  if (resume_failed) {
    // The mission's outputs and checkpoint in DIR stay as they were.
    std::fprintf(stderr, "glossyd: resume failed: %s is left as it was\n", options.out_dir.c_str());
    return kExitFailure;
  }
  const std::uint64_t commands_refused =
      hal_thread.CommandsRefused() + hal_thread.QueueStats(5).overflows;
  const std::uint64_t post_seal = alloc::PostSealAllocations();

  // Evaluation and outputs (after the mission: these allocate).
  // Only submaps with a pose estimate (all of them unless the back end failed on the last).
  const std::span<const mission::SubmapRecord> records =
      pipeline.Records().first(pipeline.Estimated());
  std::vector<Eigen::Vector3f> estimated_cloud;
  for (const mission::SubmapRecord& r : records) {
    const geometry::Pose3& x = pipeline.Estimate(r.index);
    for (const Eigen::Vector3f& p : r.points)
      estimated_cloud.push_back(x.Transform(p.cast<double>()).cast<float>());
  }
  std::vector<StampedPose> est, dr, tru, est_bases, true_bases;
  double distance_m = 0;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const ScanRecord& s = scans[i];
    const geometry::Pose3 correction =
        s.submap < records.size()
            ? pipeline.Estimate(s.submap) * records[s.submap].dr_base.Inverse()
            : pipeline.Correction();
    est.push_back({s.stamp_us, correction * s.dead_reckoning});
    dr.push_back({s.stamp_us, s.dead_reckoning});
    tru.push_back({s.stamp_us, s.truth});
    if (i > 0) distance_m += (s.truth.t - scans[i - 1].truth.t).norm();
  }
  // True base pose of each submap: the truth at its base scan (found by its stamp).
  std::vector<geometry::Pose3> truth_base(records.size());
  std::vector<bool> has_truth_base(records.size(), false);
  for (const ScanRecord& s : scans) {
    if (s.submap < records.size() && !has_truth_base[s.submap] && s.has_truth &&
        s.stamp_us == records[s.submap].base_stamp_us) {
      truth_base[s.submap] = s.truth;
      has_truth_base[s.submap] = true;
    }
  }
  for (const mission::SubmapRecord& r : records) {
    if (!has_truth_base[r.index]) continue;
    est_bases.push_back({r.base_stamp_us, pipeline.Estimate(r.index)});
    true_bases.push_back({r.base_stamp_us, truth_base[r.index]});
  }
  std::uint64_t correct = 0, wrong = 0;
  std::string closures = "[";
  std::uint64_t unjudged = 0;  // accepted closures without the truth of both bases
  for (const mission::LoopAttempt& a : writer.Accepted()) {
    if (a.candidate >= records.size() || a.query >= records.size()) continue;
    if (!has_truth_base[a.candidate] || !has_truth_base[a.query]) {
      ++unjudged;
      if (closures.size() > 1) closures += ',';
      AppendFormat(closures,
                   "{\"query\":%u,\"candidate\":%u,\"correct\":null,\"xy_error_m\":null,"
                   "\"yaw_error_deg\":null}",
                   a.query, a.candidate);
      continue;
    }
    const LoopCheck check =
        a.partial ? CheckPartialLoopClosure(a.measured_xyh, a.covariance, truth_base[a.candidate],
                                            truth_base[a.query])
                  : CheckLoopClosure(a.measured_xyh, truth_base[a.candidate], truth_base[a.query]);
    (check.correct ? correct : wrong) += 1;
    if (closures.size() > 1) closures += ',';
    AppendFormat(closures, "{\"query\":%u,\"candidate\":%u,\"partial\":%s,\"correct\":%s,", a.query,
                 a.candidate, a.partial ? "true" : "false", check.correct ? "true" : "false");
    closures += "\"xy_error_m\":" + Num(check.xy_error_m) +
                ",\"yaw_error_deg\":" + Num(check.yaw_error_rad * 180.0 / M_PI) + "}";
  }
  closures += "]";
  Result<CloudError> c2c = CloudToCloud(estimated_cloud, truth_cloud);
  double u_r_mean = 0;
  for (double u : u_r_history) u_r_mean += u;
  if (!u_r_history.empty()) u_r_mean /= static_cast<double>(u_r_history.size());
  const mapping::MapCounts& counts = pipeline.Map().Counts();
  const hal::VehicleStatus& vs = vehicle;

  std::string metrics = "{";
  AppendFormat(metrics, "\"method\":\"%s\",\"world\":\"%s\",\"seed\":%llu,\"submaps\":%u,",
               std::string(config::PolicyMethodName(c.policy.method)).c_str(),
               Escaped(world.name).c_str(), static_cast<unsigned long long>(c.hal.seed),
               pipeline.Submaps());
  AppendFormat(metrics, "\"end\":\"%s\",\"scans\":%zu,", end_reason.c_str(), scans.size());
  if (c2c.ok()) {
    AppendFormat(metrics, "\"cloud_to_cloud\":{\"points\":%zu,", c2c->points);
    metrics += "\"mean_m\":" + Num(c2c->mean_m) + ",\"median_m\":" + Num(c2c->median_m) +
               ",\"p95_m\":" + Num(c2c->p95_m) + ",\"max_m\":" + Num(c2c->max_m) + "},";
  } else {
    metrics += "\"cloud_to_cloud\":null,";
  }
  AppendFormat(
      metrics,
      "\"loop_closures\":{\"attempted\":%llu,\"accepted\":%llu,\"correct\":%llu,\"wrong\":%llu,"
      "%s\"accepted_list\":",
      static_cast<unsigned long long>(pipeline.Loops().Stats().attempted),
      static_cast<unsigned long long>(pipeline.Loops().Stats().accepted),
      static_cast<unsigned long long>(correct), static_cast<unsigned long long>(wrong),
      unjudged > 0 ? ("\"unjudged\":" + std::to_string(unjudged) + ",").c_str() : "");
  metrics += closures + "},";
  metrics += "\"u_r\":{\"final\":" + Num(pipeline.LastUr()) + ",\"mean\":" + Num(u_r_mean) +
             ",\"history\":[";
  for (std::size_t i = 0; i < u_r_history.size(); ++i)
    metrics += (i > 0 ? "," : "") + Num(u_r_history[i]);
  metrics += "]},";
  AppendFormat(metrics,
               "\"map\":{\"voxels\":%" PRIu64 ",\"known\":%" PRIu64 ",\"occupied\":%" PRIu64 ",",
               counts.voxels, counts.known, counts.occupied);
  metrics += "\"observed_fraction\":" + Num(counts.ObservedFraction()) + "},";
  metrics += "\"ate_rmse_m\":" + Num(AteRmse(est_bases, true_bases)) +
             ",\"ate_rmse_deadreckoning_m\":" + Num(AteRmse(dr, tru)) +
             ",\"distance_m\":" + Num(distance_m);
  AppendFormat(
      metrics,
      ",\"revisits\":%llu,\"collisions\":%u,\"waypoints_abandoned\":%u,"
      "\"per_scan_heap_allocations\":%llu,\"hal_heap_allocations\":%llu,\"allocation_hook\":%s,"
      "\"commands_refused\":%llu,"
      "\"truth_mismatches\":%llu,\"dropped_returns\":%llu}\n",
      static_cast<unsigned long long>(pipeline.Policy().Revisits()), vs.collisions,
      vs.waypoints_abandoned, static_cast<unsigned long long>(per_scan_allocations),
      static_cast<unsigned long long>(hal_thread.Allocations()),
      alloc::AllocationHookInstalled() ? "true" : "false",
      static_cast<unsigned long long>(commands_refused),
      static_cast<unsigned long long>(truth_mismatches),
      static_cast<unsigned long long>(pipeline.DroppedReturns()));

  metrics.pop_back();  // "}\n"
  metrics.pop_back();
  {
    // What dead reckoning made of sensor faults (docs/reliability.md, "Sensor faults").
    const nav::DeadReckoning& nav = pipeline.Navigation();
    AppendFormat(metrics,
                 ",\"dead_reckoning\":{\"dvl_without_lock\":%llu,\"attitude_spikes\":%llu,"
                 "\"frozen_depth_readings\":%llu,\"scans_without_return\":%llu,",
                 static_cast<unsigned long long>(nav.LostLock()),
                 static_cast<unsigned long long>(nav.AttitudeSpikes()),
                 static_cast<unsigned long long>(nav.FrozenReadings()),
                 static_cast<unsigned long long>(pipeline.BlankScans()));
    metrics += "\"held_s\":" + Num(nav.HoldSecondsAt(last_stamp)) +
               ",\"depth_frozen_s\":" + Num(nav.DepthFrozenSeconds()) + "}";
  }
  {
    // The capacities' use, and what was refused for them (docs/reliability.md, "Capacities").
    std::array<status::Capacity, status::Snapshot::kMaxCapacities> caps{};
    const std::uint32_t n = pipeline.FillCapacities(caps);
    metrics += ",\"capacities\":{";
    for (std::uint32_t i = 0; i < n; ++i) {
      const status::Capacity& k = caps[i];
      AppendFormat(metrics,
                   "%s\"%.*s\":{\"capacity\":%llu,\"used\":%llu,\"high_water\":%llu,"
                   "\"refused\":%llu}",
                   i > 0 ? "," : "", static_cast<int>(k.name.view().size()), k.name.view().data(),
                   static_cast<unsigned long long>(k.stats.capacity),
                   static_cast<unsigned long long>(k.stats.used),
                   static_cast<unsigned long long>(k.stats.high_water),
                   static_cast<unsigned long long>(k.stats.overflows));
    }
    metrics += "}";
  }
  metrics += ",\"collision_list\":[";
  for (std::size_t i = 0; i < collision_list.size(); ++i) {
    const Collision& k = collision_list[i];
    AppendFormat(metrics, "%s{\"stamp_us\":%" PRId64 ",\"true_position\":", i > 0 ? "," : "",
                 k.stamp_us);
    metrics += Xyh(Eigen::Vector3d(k.where.x_m, k.where.y_m, k.where.z_m)) + "}";
  }
  metrics += "]}\n";

  // Wall-clock figures: not reproducible, so not in metrics.json.
  std::string timings = "{\"stages\":{";
  for (std::size_t i = 0; i < mission::kStageCount; ++i) {
    const mission::StageTime& t = pipeline.Timing(static_cast<mission::Stage>(i));
    if (i > 0) timings += ',';
    timings += "\"" + std::string(mission::StageName(static_cast<mission::Stage>(i))) +
               "\":{\"mean_ms\":" + Num(t.mean_ms) + ",\"max_ms\":" + Num(t.max_ms) +
               ",\"total_ms\":" + Num(t.total_ms) + ",\"runs\":" + std::to_string(t.runs) + "}";
  }
  timings += "},\"per_scan_ms_by_submap\":[";
  for (std::size_t i = 0; i < std::min<std::size_t>(pipeline.Submaps(), scan_ms_by_submap.size());
       ++i) {
    if (i > 0) timings += ',';
    timings += Num(scans_by_submap[i] == 0 ? 0.0 : scan_ms_by_submap[i] / scans_by_submap[i]);
  }
  const double wall_s = std::chrono::duration<double>(WallClock::now() - wall0).count();
  timings += "],\"runtime\":{\"pace\":\"" + std::string(HalPaceName(hal_thread.Pace())) +
             "\",\"deadline_s\":" + Num(deadline_s) + ",\"back_end_max_s\":" + Num(back_end_max_s) +
             ",\"back_end_p99_s\":" + Num(Percentile(back_end_s, 0.99)) +
             ",\"deadline_overruns\":" + std::to_string(deadline_overruns) +
             ",\"decisions_held\":" + std::to_string(pipeline.Policy().HeldBehind()) +
             ",\"samples_after_end\":" + std::to_string(samples_after_end) +
             ",\"scans_refused\":" + std::to_string(pipeline.ScansRefused()) + ",\"queues\":{";
  const auto append_queue = [&](bool first, const char* name, const alloc::ResourceStats& q) {
    AppendFormat(timings, "%s\"%s\":{\"capacity\":%llu,\"high_water\":%llu,\"overflows\":%llu}",
                 first ? "" : ",", name, static_cast<unsigned long long>(q.capacity),
                 static_cast<unsigned long long>(q.high_water),
                 static_cast<unsigned long long>(q.overflows));
  };
  for (std::size_t i = 0; i < hal_thread.QueueCount(); ++i)
    append_queue(i == 0, HalThread::QueueName(i), hal_thread.QueueStats(i));
  append_queue(false, kSubmapQueueName, pipeline.SubmapQueue());
  timings += "},\"streams\":{";
  const std::array<hal::StreamStats, hal::kStreamCount> streams = hal_thread.StreamStats();
  for (std::size_t k = 0; k < hal::kStreamCount; ++k) {
    const hal::StreamStats& st = streams[k];
    AppendFormat(
        timings,
        "%s\"%s\":{\"received\":%llu,\"delivered\":%llu,\"rejected\":%llu,"
        "\"missed\":%llu,\"gaps\":%llu,\"restarts\":%llu,\"largest_gap_s\":",
        k > 0 ? "," : "", hal::StreamName(static_cast<hal::Stream>(k)),
        static_cast<unsigned long long>(st.received), static_cast<unsigned long long>(st.delivered),
        static_cast<unsigned long long>(st.TotalRejected()),
        static_cast<unsigned long long>(st.missed), static_cast<unsigned long long>(st.gaps),
        static_cast<unsigned long long>(st.restarts));
    timings += Num(static_cast<double>(st.largest_gap_us) * 1e-6) + ",\"reasons\":{";
    for (std::size_t r = 0; r < hal::kRejectReasonCount; ++r) {
      AppendFormat(timings, "%s\"%s\":%llu", r > 0 ? "," : "",
                   hal::RejectReasonName(static_cast<hal::RejectReason>(r)),
                   static_cast<unsigned long long>(st.rejected[r]));
    }
    timings += "}}";
  }
  timings += "}";
  if (measure_latency) {
    timings += ",\"sample_to_front_end_ms\":{\"p50\":" + Num(Percentile(latency_ms, 0.5)) +
               ",\"p99\":" + Num(Percentile(latency_ms, 0.99)) +
               ",\"max\":" + Num(Percentile(latency_ms, 1.0)) + "}";
  }
  {
    // Resident memory after each back end against the plan (docs/reliability.md, "Long
    // missions"): what the process had before the plan, plus the plan's budget, bounds it.
    constexpr double kMiB = 1024.0 * 1024.0;
    std::size_t max_rss = 0;
    for (std::size_t b : rss_bytes) max_rss = std::max(max_rss, b);
    timings +=
        "},\"memory\":{\"rss_before_plan_mib\":" +
        Num(static_cast<double>(options.rss_before_plan_bytes) / kMiB) +
        ",\"plan_budgeted_mib\":" + Num(static_cast<double>(plan.BudgetedBytes()) / kMiB) +
        ",\"plan_heap_bounds_mib\":" + Num(static_cast<double>(plan.HeapBoundBytes()) / kMiB) +
        ",\"rss_max_mib\":" + Num(static_cast<double>(max_rss) / kMiB) +
        ",\"rss_mib_per_submap\":[";
    for (std::size_t i = 0; i < rss_bytes.size(); ++i)
      timings += (i > 0 ? "," : "") + Num(static_cast<double>(rss_bytes[i]) / kMiB);
    timings += "],\"back_end_s_per_submap\":[";
    for (std::size_t i = 0; i < back_end_s.size(); ++i)
      timings += (i > 0 ? "," : "") + Num(back_end_s[i]);
    timings += "]";
  }
  timings += "},\"wall_s\":" + Num(wall_s) +
             ",\"post_seal_heap_allocations\":" + std::to_string(post_seal) + "}\n";

  const std::string& dir = options.out_dir;
  std::vector<Status> written;
  written.push_back(WritePointsPly(Path(dir, "map.ply"), estimated_cloud));
  written.push_back(WritePointsPly(Path(dir, "map_truth.ply"), truth_cloud));
  written.push_back(WriteTum(Path(dir, "trajectory_estimated.tum"), est));
  written.push_back(WriteTum(Path(dir, "trajectory_deadreckoning.tum"), dr));
  written.push_back(WriteTum(Path(dir, "trajectory_truth.tum"), tru));
  written.push_back(WriteFileAtomically(Path(dir, "graph.g2o"), FormatGraph(pipeline.Graph())));
  written.push_back(WriteFileAtomically(Path(dir, "events.jsonl"), events));
  written.push_back(WriteFileAtomically(Path(dir, "metrics.json"), metrics));
  written.push_back(WriteFileAtomically(Path(dir, "timings.json"), timings));
  {
    const std::string bt = Path(dir, "map.bt");
    Status s = pipeline.Map().WriteBt(bt + ".tmp");
    if (s.ok()) {
      std::filesystem::rename(bt + ".tmp", bt, ec);
      if (ec) s = Status::Error(ErrorCode::kIoError, "%s: %s", bt.c_str(), ec.message().c_str());
    }
    written.push_back(s);
  }
  if (recording) {
    Status s = recorder.Close();
    if (s.ok()) {
      std::fprintf(stderr, "glossyd: recorded %llu records (%llu bytes) in %s\n",
                   static_cast<unsigned long long>(recorder.Stats().records),
                   static_cast<unsigned long long>(recorder.Stats().bytes),
                   options.record_log.c_str());
    } else {
      s = Status::Error(s.code(), "--record: %s", s.c_str());
    }
    written.push_back(s);
  }
  if (replaying) {
    // The decisions against the log's commands: every difference counted, the first in words.
    command_check.Finish();
    const hal::replay::CommandCheckStats& k = command_check.Stats();
    const std::string first = command_check.FirstDifference();
    const Status& read_error = replay->Reader().Error();
    std::string report = "{\"log\":\"" + Escaped(c.hal.replay_file) + "\",";
    AppendFormat(report,
                 "\"recorded_config_hash\":\"%016" PRIx64 "\",\"config_hash\":\"%016" PRIx64
                 "\",\"config_matches_log\":%s,\"samples\":%llu,\"skipped_records\":%llu,",
                 replay->Reader().Header().config_hash, config_hash,
                 config_matches_log ? "true" : "false", static_cast<unsigned long long>(samples),
                 static_cast<unsigned long long>(replay->Skipped()));
    AppendFormat(
        report,
        "\"commands\":{\"sent\":%llu,\"matched\":%llu,\"differing\":%llu,"
        "\"unsent\":%llu,\"first_difference\":",
        static_cast<unsigned long long>(k.sent), static_cast<unsigned long long>(k.matched),
        static_cast<unsigned long long>(k.differing), static_cast<unsigned long long>(k.unsent));
    report += first.empty() ? "null" : "\"" + Escaped(first) + "\"";
    report += "},\"log_error\":";
    report += read_error.ok() ? "null" : "\"" + Escaped(read_error.c_str()) + "\"";
    report += "}\n";
    written.push_back(WriteFileAtomically(Path(dir, "replay.json"), report));
    if (k.differing == 0) {
      std::fprintf(stderr, "glossyd: replay: all %llu commands sent are the log's\n",
                   static_cast<unsigned long long>(k.sent));
    } else {
      std::fprintf(stderr, "glossyd: replay: %llu of %llu commands sent differ from the log; %s\n",
                   static_cast<unsigned long long>(k.differing),
                   static_cast<unsigned long long>(k.sent), first.c_str());
    }
    if (k.unsent > 0) {
      std::fprintf(stderr, "glossyd: replay: the log has %llu more commands than were sent\n",
                   static_cast<unsigned long long>(k.unsent));
    }
  }
  int code = resume_failed || checkpoint_failures > 0 ? kExitFailure : kExitOk;
  for (const Status& s : written) {
    if (!s.ok()) {
      std::fprintf(stderr, "glossyd: %s\n", s.c_str());
      code = kExitFailure;
    }
  }
  std::printf(
      "{\"hal\":\"%s\",\"method\":\"%s\",\"world\":\"%s\",\"seed\":%llu,\"submaps\":%u,"
      "\"end\":\"%s\","
      "\"cloud_to_cloud_mean_m\":%s,\"loop_closures\":%llu,\"wrong_loop_closures\":%llu,"
      "\"revisits\":%llu,\"final_u_r\":%s,\"collisions\":%u,\"per_scan_heap_allocations\":%llu,"
      "\"commands_differing\":%s,\"out\":\"%s\",\"wall_s\":%.2f}\n",
      backend_name.c_str(), std::string(config::PolicyMethodName(c.policy.method)).c_str(),
      Escaped(world.name).c_str(), static_cast<unsigned long long>(c.hal.seed), pipeline.Submaps(),
      end_reason.c_str(), c2c.ok() ? Num(c2c->mean_m).c_str() : "null",
      static_cast<unsigned long long>(pipeline.Loops().Stats().accepted),
      static_cast<unsigned long long>(wrong),
      static_cast<unsigned long long>(pipeline.Policy().Revisits()), Num(pipeline.LastUr()).c_str(),
      vs.collisions, static_cast<unsigned long long>(per_scan_allocations),
      replaying ? std::to_string(command_check.Stats().differing).c_str() : "null",
      Escaped(dir).c_str(), wall_s);
  std::fflush(stdout);
  ended = true;  // the outputs are written (both ends have stopped: this thread publishes all)
  fill_back_end_status();
  publish_back_end();
  publish();
  if (server.running() && options.linger_s > 0 && end_reason != "signal") {
    // The outputs are written; the status stays up for the operator (SIGINT/SIGTERM ends it).
    const auto until = WallClock::now() + std::chrono::duration_cast<WallClock::duration>(
                                              std::chrono::duration<double>(options.linger_s));
    while (stop == 0 && WallClock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  server.Stop();
  return code;
}

}  // namespace glossy::firmware_app
