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

int Usage(const std::string& e) {
  std::fprintf(stderr, "glossy map: %s\n%s", e.c_str(), kUsage);
  return app::kExitUsage;
}

geometry::Pose3 ToPose(const hal::PoseXyzRpy& p) {
  return {geometry::FromEulerZYX(p.roll_rad, p.pitch_rad, p.yaw_rad), geometry::Vec3(p.x_m, p.y_m, p.z_m)};
}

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

  replay::LogReader reader;
  if (Status s = reader.Open(log); !s.ok()) {
    std::fprintf(stderr, "glossy map: %s\n", s.c_str());
    return app::kExitFailure;
  }
  hal::ValidationOptions vo;
  vo.beams_per_scan = static_cast<std::uint16_t>(c.capacities.beams_per_scan);
  vo.water_density_kgm3 = c.hal.water_density_kgm3;
  vo.atmospheric_pressure_pa = c.hal.atmospheric_pressure_pa;
  nav::DeadReckoning dr;
  hal::TrueScan truth{};
  bool have_truth = false;
  std::vector<std::unique_ptr<mapping::SubmapMap>> submaps;
  std::vector<geometry::Pose3> bases;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  mapping::GlobalMap global;
  bool global_ready = false;
  geometry::Pose3 base_inverse;
  std::uint32_t scans_in_submap = 0;
  std::uint64_t scans = 0, rejected = 0, no_pose = 0;
  bool capped = false;
  const auto per_submap = static_cast<std::uint32_t>(c.capacities.scans_per_submap);
  const Eigen::Vector3d vehicle_box(c.planner.vehicle_box_m[0], c.planner.vehicle_box_m[1],
                                    c.planner.vehicle_box_m[2]);

  replay::Record rec;
  replay::ReadOutcome o;
  while ((o = reader.Next(rec)) == replay::ReadOutcome::kRecord) {
    if (rec.type == static_cast<std::uint16_t>(replay::RecordType::kTrueScan)) {
      have_truth = replay::DecodeTrueScan(rec.stamp_us, rec.payload, truth).ok();
      continue;
    }
    if (rec.type < 1 || rec.type > 5) continue;
    hal::SensorSample s;
    if (Status st = replay::DecodeSample(static_cast<replay::RecordType>(rec.type), rec.stamp_us, rec.payload, s);
        !st.ok()) {
      std::fprintf(stderr, "glossy map: %s: byte %llu: %s\n", log.c_str(),
                   static_cast<unsigned long long>(rec.offset), st.c_str());
      return app::kExitFailure;
    }
    hal::RejectReason why{};
    if (!hal::CheckSample(s, vo, why)) {
      ++rejected;
      continue;
    }
    if (auto* d = std::get_if<hal::DepthSample>(&s)) d->depth_m = hal::DepthFromPressure(d->pressure_pa, vo);
    dr.OnSample(s);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr) continue;
    geometry::Pose3 vehicle;
    if (use_truth) {
      if (!have_truth || truth.seq != scan->seq || truth.stamp_us != scan->stamp_us) {
        ++no_pose;
        continue;
      }
      vehicle = ToPose(truth.vehicle);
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
      submaps.push_back(std::make_unique<mapping::SubmapMap>(c.map.voxel_resolution_m));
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
  if (o == replay::ReadOutcome::kError) {
    std::fprintf(stderr, "glossy map: %s (mapping the good prefix)\n", reader.Error().c_str());
  }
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
              "\"octree_bytes\":%zu,\"bt\":\"%s\",\"ply\":\"%s\",\"complete\":%s,\"capped\":%s,\"time_s\":%.3f}\n",
              log.c_str(), poses.c_str(), submaps.size(), static_cast<unsigned long long>(scans),
              static_cast<unsigned long long>(rejected), static_cast<unsigned long long>(no_pose),
              static_cast<unsigned long long>(n.voxels), static_cast<unsigned long long>(n.known),
              static_cast<unsigned long long>(n.occupied), static_cast<unsigned long long>(n.free),
              n.ObservedFraction(), static_cast<unsigned long long>(global.Stats().out_of_volume),
              global.OctreeNodes(), global.OctreeBytes(), bt.c_str(), ply.c_str(),
              o == replay::ReadOutcome::kError ? "false" : "true", capped ? "true" : "false", seconds);
  return o == replay::ReadOutcome::kError ? app::kExitFailure : app::kExitOk;
}

}  // namespace glossy::tools
