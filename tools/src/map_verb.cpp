// SPDX-License-Identifier: MIT
// glossy map LOG --poses deadreckoning|true --out DIR: submap maps and the global map from a log.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "app/components.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"
#include "nav/dead_reckoning.hpp"
#include "replay/replay_hal.hpp"
#include "sim/sim_hal.hpp"
#include "submap/submap_builder.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy map LOG [--poses deadreckoning|true] --out DIR [--config FILE] [--set path=value]...\n"
    "Cuts the log's sonar scans into submaps of capacities.scans_per_submap scans, ray-inserts\n"
    "each into its submap's OctoMap (map.voxel_resolution_m), fuses the submaps at their base\n"
    "poses into the global map (map.volume_*_m, initial free space around the first pose), and\n"
    "writes DIR/map.bt (octovis reads it) and DIR/map.ply (occupied voxel centres). Poses come\n"
    "from dead reckoning (default) or from the simulator's ground truth in the log (--poses true).\n";

int Usage(const std::string& message) { return UsageError("map", message, kUsage); }

}  // namespace

int RunMap(int argc, char** argv) {
  app::ConfigArgs cargs;
  std::string log, out, poses = "deadreckoning";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    std::string error;
    if (cargs.Consume(argc, argv, i, error)) continue;
    if (!error.empty()) return Usage(error);
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return app::kExitOk;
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
  if (!app::LoadOrReport("glossy map", cargs, c)) return app::kExitFailure;
  const auto t0 = std::chrono::steady_clock::now();

  // Samples through the HAL's own replay (validation, depth from pressure, counters); the
  // log's ground truth through its evaluation-only side channel.
  replay::ReplayOptions ro;
  ro.validation = sim::ValidationFromConfig(c);
  replay::ReplayHal replay(ro);
  if (Status s = replay.Open(log); !s.ok()) {
    std::fprintf(stderr, "glossy map: %s\n", s.c_str());
    return app::kExitFailure;
  }
  hal::LatestTruth truth;
  if (use_truth) replay.SetTruthSink(&truth);
  hal::SensorSource& sensors = replay;
  nav::DeadReckoning dr;
  std::vector<std::unique_ptr<mapping::OwnedSubmapMap>> submaps;
  std::vector<geometry::Pose3> bases;
  std::vector<std::byte> memory;
  alloc::Arena arena;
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
      vehicle = submap::ToPose3(truth.Scan().vehicle);
    } else {
      if (!dr.Ready()) {
        ++no_pose;
        continue;
      }
      vehicle = dr.Pose3At(scan->stamp_us);
    }
    if (!global_ready) {
      const mapping::GlobalMapOptions mo = app::MapOptionsFromConfig(c, vehicle.t);
      memory.resize(mapping::GlobalMap::RequiredBytes(mo));
      arena.Init(memory);
      if (Status st = global.Init(arena, mo); !st.ok()) {
        std::fprintf(stderr, "glossy map: %s\n", st.c_str());
        return app::kExitFailure;
      }
      global_ready = true;
    }
    if (scans_in_submap == 0) {
      if (submaps.size() >= c.capacities.max_submaps) {
        capped = true;  // capacities.max_submaps reached: the rest of the log is not mapped
        break;
      }
      submaps.push_back(std::make_unique<mapping::OwnedSubmapMap>(c.map.voxel_resolution_m,
                                                                  app::SubmapMapCapacityFromConfig(c)));
      bases.push_back(vehicle);
      base_inverse = vehicle.Inverse();
    }
    submaps.back()->InsertScan(*scan, base_inverse * vehicle * submap::MountPose(scan->fan));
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
  for (int k = 0; k < hal::kStreamCount; ++k) rejected += sensors.Stats(static_cast<hal::Stream>(k)).TotalRejected();
  if (capped) {
    std::fprintf(stderr, "glossy map: %s: capacities.max_submaps (%llu) reached; the rest of the log is not mapped\n",
                 log.c_str(), static_cast<unsigned long long>(c.capacities.max_submaps));
  }
  if (global_ready && scans_in_submap > 0) {  // the last, partial submap
    global.Fuse(static_cast<std::uint32_t>(submaps.size() - 1), *submaps.back(), bases.back());
  }
  if (!global_ready) {
    std::fprintf(stderr, "glossy map: %s: no sonar scan with a pose\n", log.c_str());
    return app::kExitFailure;
  }
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  const std::string bt = (std::filesystem::path(out) / "map.bt").string();
  const std::string ply = (std::filesystem::path(out) / "map.ply").string();
  for (const Status& st : {global.WriteBt(bt), global.WriteOccupiedPly(ply)}) {
    if (!st.ok()) {
      std::fprintf(stderr, "glossy map: %s\n", st.c_str());
      return app::kExitFailure;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const mapping::MapCounts& n = global.Counts();
  std::printf("{\"log\":\"%s\",\"poses\":\"%s\",\"submaps\":%zu,\"scans\":%llu,\"rejected\":%llu,"
              "\"scans_without_pose\":%llu,\"voxels\":{\"volume\":%llu,\"known\":%llu,\"occupied\":%llu,"
              "\"free\":%llu},\"observed_fraction\":%.4f,\"out_of_volume\":%llu,\"octree_nodes\":%zu,"
              "\"octree_bytes\":%zu,\"octree_bound_bytes\":%zu,\"bt\":\"%s\",\"ply\":\"%s\",\"complete\":%s,\"capped\":%s,\"time_s\":%.3f}\n",
              log.c_str(), poses.c_str(), submaps.size(), static_cast<unsigned long long>(scans),
              static_cast<unsigned long long>(rejected), static_cast<unsigned long long>(no_pose),
              static_cast<unsigned long long>(n.voxels), static_cast<unsigned long long>(n.known),
              static_cast<unsigned long long>(n.occupied), static_cast<unsigned long long>(n.free),
              n.ObservedFraction(), static_cast<unsigned long long>(global.Stats().out_of_volume),
              global.OctreeNodes(), global.OctreeBytes(),
              mapping::GlobalMap::OctreeBoundBytes(global.Options()), bt.c_str(), ply.c_str(),
              damaged ? "false" : "true", capped ? "true" : "false", seconds);
  return damaged ? app::kExitFailure : app::kExitOk;
}

}  // namespace glossy::tools
