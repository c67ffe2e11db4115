// SPDX-License-Identifier: MIT
// glossy map LOG --poses deadreckoning|true --out DIR: submap maps and the global map from a log.
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "alloc/checked_size.hpp"
#include "alloc/memory_plan.hpp"
#include "hal/from_config.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/from_config.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"
#include "mission/from_config.hpp"
#include "nav/dead_reckoning.hpp"
#include "planning/from_config.hpp"
#include "submap/submap_builder.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy map LOG [--poses deadreckoning|true] --out DIR [--config FILE] [--set "
    "path=value]...\n"
    "Cuts the log's sonar scans into submaps of capacities.scans_per_submap scans, ray-inserts\n"
    "each into its submap's OctoMap (map.voxel_resolution_m), fuses the submaps at their base\n"
    "poses into the global map (map.volume_*_m, initial free space around the first pose), and\n"
    "writes DIR/map.bt (octovis reads it) and DIR/map.ply (occupied voxel centres). Poses come\n"
    "from dead reckoning (default) or from the simulator's ground truth in the log (--poses "
    "true).\n"
    "Its memory is planned from the configuration before the log is read (global map grid, submap\n"
    "maps, OctoMap's heap bound); a plan over memory.budget_bytes is refused (exit 1).\n";

int Usage(const std::string& message) { return UsageError("map", message, kUsage); }

// "out_of_range 50, non_finite 2": the rejections of one stream by reason ("" when none).
std::string ByReason(const hal::StreamStats& st) {
  std::string out;
  for (int k = 0; k < hal::kRejectReasonCount; ++k) {
    const std::uint64_t n = st.rejected[static_cast<std::size_t>(k)];
    if (n == 0) continue;
    if (!out.empty()) out += ", ";
    out += hal::RejectReasonName(static_cast<hal::RejectReason>(k));
    out += ' ';
    out += std::to_string(n);
  }
  return out;
}

// The streams and ground truth of a replay with their rejections, by reason: as text
// ("sonar 50 (out_of_range 50); true_scan 3 (non_finite 3)") and as JSON
// ({"sonar":{"out_of_range":50},"true_scan":{"non_finite":3}}).
void Rejections(const hal::replay::ReplayHal& replay, std::string& text, std::string& json) {
  struct Named {
    const char* name;
    const hal::StreamStats* stats;
  };
  std::vector<Named> all;
  for (int k = 0; k < hal::kStreamCount; ++k) {
    const auto s = static_cast<hal::Stream>(k);
    all.push_back({hal::StreamName(s), &static_cast<const hal::SensorSource&>(replay).Stats(s)});
  }
  all.push_back({"true_pose", &replay.TruePoseStats()});
  all.push_back({"true_scan", &replay.TrueScanStats()});
  text.clear();
  json.assign(1, '{');  // not = "{": GCC 12 warns -Wrestrict falsely on it
  for (const Named& n : all) {
    if (n.stats->TotalRejected() == 0) continue;
    if (!text.empty()) text += "; ";
    text += n.name;
    text += ' ';
    text += std::to_string(n.stats->TotalRejected());
    text += " (";
    text += ByReason(*n.stats);
    text += ')';
    if (json.size() > 1) json += ',';
    json += '"';
    json += n.name;
    json += "\":{";
    bool comma = false;
    for (int k = 0; k < hal::kRejectReasonCount; ++k) {
      const std::uint64_t v = n.stats->rejected[static_cast<std::size_t>(k)];
      if (v == 0) continue;
      if (comma) json += ',';
      json += '"';
      json += hal::RejectReasonName(static_cast<hal::RejectReason>(k));
      json += "\":";
      json += std::to_string(v);
      comma = true;
    }
    json += '}';
  }
  json += '}';
}

int Map(int argc, char** argv) {
  firmware_app::ConfigArgs cargs;
  std::string log, out, poses = "deadreckoning";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    std::string error;
    if (cargs.Consume(argc, argv, i, error)) continue;
    if (!error.empty()) return Usage(error);
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    }
    if (a == "--poses" || a == "--out") {
      if (i + 1 >= argc) return Usage(a + " needs a value");
      (a == "--poses" ? poses : out) = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else if (log.empty()) {
      log = a;
    } else {
      return Usage("more than one LOG");
    }
  }
  if (log.empty() || out.empty()) return Usage("needs LOG and --out DIR");
  if (poses != "deadreckoning" && poses != "true") return Usage("--poses is deadreckoning or true");
  const bool use_truth = poses == "true";
  config::Config c;
  if (!firmware_app::LoadOrReport("glossy map", cargs, c)) return firmware_app::kExitFailure;
  const auto t0 = std::chrono::steady_clock::now();

  // glossy map's memory, planned from the configuration before anything is read (glossyd's
  // MemoryPlan, docs/maps.md): the global map's grid and every submap map in arenas, OctoMap's
  // heap for the mirror map.bt is written from (bounded by the volume) and the key ray. Sizes
  // are checked (alloc::CheckedSize): a volume too large for 64 bits is refused as an overflow.
  const mapping::GlobalMapOptions sizing =
      mapping::MapOptionsFromConfig(c, Eigen::Vector3d::Zero());
  const mapping::SubmapMapCapacity submap_capacity = mapping::SubmapMapCapacityFromConfig(c);
  alloc::MemoryPlan plan;
  Status planned = plan.Add("map.global", mapping::GlobalMap::RequiredBytes(sizing),
                            "GlobalMap::RequiredBytes(map volume / voxel_resolution_m)");
  if (planned.ok()) {
    planned = plan.Add("map.submaps",
                       (alloc::CheckedSize(c.capacities.max_submaps) *
                        mapping::SubmapMap::RequiredBytes(submap_capacity))
                           .value(),
                       "max_submaps x SubmapMap::RequiredBytes");
  }
  if (planned.ok()) {
    planned = plan.AddHeapBound("map.octree", mapping::GlobalMap::OctreeBoundBytes(sizing),
                                "GlobalMap::OctreeBoundBytes(map volume): the mirror of map.bt");
  }
  if (planned.ok()) {
    planned = plan.AddHeapBound("map.octomap_keys", mapping::GlobalMap::FixedHeapBytes(),
                                "GlobalMap::FixedHeapBytes()");
  }
  if (planned.ok()) planned = plan.Reserve(c.memory.budget_bytes, /*prefault=*/false);
  if (!planned.ok()) {
    std::fprintf(stderr, "glossy map: refusing to map %s: %s\n", log.c_str(), planned.c_str());
    return firmware_app::kExitFailure;
  }

  // Samples through the HAL's own replay (validation, depth from pressure, counters); the
  // log's ground truth through its evaluation-only side channel.
  hal::replay::ReplayOptions ro;
  ro.validation = hal::ValidationFromConfig(c);
  hal::replay::ReplayHal replay(ro);
  if (Status s = replay.Open(log); !s.ok()) {
    std::fprintf(stderr, "glossy map: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  hal::LatestTruth truth;
  if (use_truth) replay.SetTruthSink(&truth);
  hal::SensorSource& sensors = replay;
  nav::DeadReckoning dr;
  dr.Configure(mission::DeadReckoningFaultsFromConfig(c));  // as the mission's
  std::vector<std::unique_ptr<mapping::SubmapMap>> submaps;
  std::vector<geometry::Pose3> bases;
  alloc::Arena& global_arena = *plan.Get("map.global");
  alloc::Arena& submap_arena = *plan.Get("map.submaps");
  mapping::GlobalMap global;
  bool global_ready = false;
  geometry::Pose3 base_inverse;
  std::uint32_t scans_in_submap = 0;
  std::uint64_t scans = 0, no_pose = 0;
  bool capped = false;
  const auto per_submap = static_cast<std::uint32_t>(c.capacities.scans_per_submap);
  const Eigen::Vector3d vehicle_box(c.planner.vehicle_box_m[0], c.planner.vehicle_box_m[1],
                                    c.planner.vehicle_box_m[2]);

  hal::SensorSample s;
  hal::NextResult r;
  while ((r = sensors.Next(s, 0)).outcome == hal::NextOutcome::kSample) {
    dr.OnSample(s);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr) continue;
    geometry::Pose3 vehicle;
    if (use_truth) {
      if (!truth.Matches(*scan)) {
        ++no_pose;
        continue;
      }
      vehicle = hal::ToPose3(truth.Scan().vehicle);
    } else {
      if (!dr.Ready()) {
        ++no_pose;
        continue;
      }
      vehicle = dr.Pose3At(scan->stamp_us);
    }
    if (!global_ready) {
      const mapping::GlobalMapOptions mo = mapping::MapOptionsFromConfig(c, vehicle.t);
      if (Status st = global.Init(global_arena, mo); !st.ok()) {
        std::fprintf(stderr, "glossy map: %s\n", st.c_str());
        return firmware_app::kExitFailure;
      }
      global_ready = true;
    }
    if (scans_in_submap == 0) {
      if (submaps.size() >= c.capacities.max_submaps) {
        capped = true;  // capacities.max_submaps reached: the rest of the log is not mapped
        break;
      }
      submaps.push_back(std::make_unique<mapping::SubmapMap>(c.map.voxel_resolution_m));
      if (Status st = submaps.back()->Init(submap_arena, submap_capacity); !st.ok()) {
        std::fprintf(stderr, "glossy map: %s\n", st.c_str());  // the plan sized it: a bug
        return firmware_app::kExitFailure;
      }
      bases.push_back(vehicle);
      base_inverse = vehicle.Inverse();
    }
    submaps.back()->InsertScan(*scan, base_inverse * vehicle * hal::MountPose(scan->fan));
    submaps.back()->InsertVehicle(base_inverse * vehicle, vehicle_box);
    ++scans;
    if (++scans_in_submap == per_submap) {
      global.Fuse(static_cast<std::uint32_t>(submaps.size() - 1), *submaps.back(), bases.back());
      scans_in_submap = 0;
    }
  }
  const bool damaged = r.outcome == hal::NextOutcome::kError;
  if (damaged) std::fprintf(stderr, "glossy map: %s (mapping the good prefix)\n", r.status.c_str());
  std::uint64_t rejected = 0;
  for (int k = 0; k < hal::kStreamCount; ++k)
    rejected += sensors.Stats(static_cast<hal::Stream>(k)).TotalRejected();
  std::string rejected_text, rejected_json;
  Rejections(replay, rejected_text, rejected_json);
  if (capped) {
    std::fprintf(stderr,
                 "glossy map: %s: capacities.max_submaps (%llu) reached; the rest of the log is "
                 "not mapped\n",
                 log.c_str(), static_cast<unsigned long long>(c.capacities.max_submaps));
  }
  if (global_ready && scans_in_submap > 0) {  // the last, partial submap
    global.Fuse(static_cast<std::uint32_t>(submaps.size() - 1), *submaps.back(), bases.back());
  }
  if (!global_ready) {
    // Say why: every scan rejected (by reason), or none had a pose (dead reckoning never
    // started, or no valid true scan matched), or the log has no scans.
    const hal::StreamStats& sonar = sensors.Stats(hal::Stream::kSonar);
    std::fprintf(stderr,
                 "glossy map: %s: no sonar scan to map: %llu read, %llu rejected, %llu without a "
                 "%s pose%s%s\n",
                 log.c_str(), static_cast<unsigned long long>(sonar.received),
                 static_cast<unsigned long long>(sonar.TotalRejected()),
                 static_cast<unsigned long long>(no_pose), use_truth ? "true" : "dead-reckoning",
                 rejected_text.empty() ? "" : "; rejected: ", rejected_text.c_str());
    return firmware_app::kExitFailure;
  }
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  const std::string bt = (std::filesystem::path(out) / "map.bt").string();
  const std::string ply = (std::filesystem::path(out) / "map.ply").string();
  for (const Status& st : {global.WriteBt(bt), global.WriteOccupiedPly(ply)}) {
    if (!st.ok()) {
      std::fprintf(stderr, "glossy map: %s\n", st.c_str());
      return firmware_app::kExitFailure;
    }
  }
  plan.RecordHeapUse("map.octree", global.OctreeHighWaterBytes());
  if (!rejected_text.empty())
    std::fprintf(stderr, "glossy map: %s: rejected: %s\n", log.c_str(), rejected_text.c_str());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const mapping::MapCounts& n = global.Counts();
  std::printf(
      "{\"log\":\"%s\",\"poses\":\"%s\",\"submaps\":%zu,\"scans\":%llu,\"rejected\":%llu,"
      "\"scans_without_pose\":%llu,\"voxels\":{\"volume\":%llu,\"known\":%llu,\"occupied\":%llu,"
      "\"free\":%llu},\"observed_fraction\":%.4f,\"out_of_volume\":%llu,\"octree_nodes\":%zu,"
      "\"octree_bytes\":%zu,\"octree_bound_bytes\":%zu,\"bt\":\"%s\",\"ply\":\"%s\",\"complete\":%"
      "s,\"capped\":%s,"
      "\"rejected_by_reason\":%s,\"planned_bytes\":%zu,\"budget_bytes\":%llu,\"time_s\":%.3f}\n",
      log.c_str(), poses.c_str(), submaps.size(), static_cast<unsigned long long>(scans),
      static_cast<unsigned long long>(rejected), static_cast<unsigned long long>(no_pose),
      static_cast<unsigned long long>(n.voxels), static_cast<unsigned long long>(n.known),
      static_cast<unsigned long long>(n.occupied), static_cast<unsigned long long>(n.free),
      n.ObservedFraction(), static_cast<unsigned long long>(global.Stats().out_of_volume),
      global.OctreeNodes(), global.OctreeBytes(),
      mapping::GlobalMap::OctreeBoundBytes(global.Options()), bt.c_str(), ply.c_str(),
      damaged ? "false" : "true", capped ? "true" : "false", rejected_json.c_str(),
      plan.BudgetedBytes(), static_cast<unsigned long long>(c.memory.budget_bytes), seconds);
  return damaged ? firmware_app::kExitFailure : firmware_app::kExitOk;
}

}  // namespace

int RunMap(int argc, char** argv) {
  // Memory is planned up front, but OctoMap and the standard library allocate too: no
  // allocation failure escapes as an abort.
  try {
    return Map(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "glossy map: out of memory (std::bad_alloc)\n");
  } catch (const std::length_error& e) {
    std::fprintf(stderr,
                 "glossy map: a size exceeds what can be allocated (std::length_error: %s)\n",
                 e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "glossy map: %s\n", e.what());
  }
  return firmware_app::kExitFailure;
}

}  // namespace glossy::tools
