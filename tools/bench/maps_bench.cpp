// SPDX-License-Identifier: MIT
// glossy bench maps / planner: scan insertion into a submap map, global re-fusion of 25 and 100
// submaps, one next-best-view call on a half-explored tank map, one revisit evaluation.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "config/config.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sim/surveys.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/from_config.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"
#include "planning/collision.hpp"
#include "planning/from_config.hpp"
#include "planning/nbv.hpp"
#include "submap/submap_builder.hpp"

namespace glossy {
namespace {

config::Config Defaults() { return *config::LoadConfig({}).config; }

const hal::sim::World& Tank() {
  static const hal::sim::World w = [] {
    hal::sim::World world;
    (void)hal::sim::LoadWorld(std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json", world);
    return world;
  }();
  return w;
}

// Submaps of the tank from the simulator along alternating surveys (true poses).
struct TankSubmaps {
  std::vector<std::unique_ptr<mapping::OwnedSubmapMap>> maps;
  std::vector<geometry::Pose3> bases;
  std::vector<hal::SonarScan> scans;              // the first submap's scans
  std::vector<geometry::Pose3> scan_sonar_poses;  // their sonar poses in its base frame
};

const TankSubmaps& Submaps(std::size_t n) {
  static TankSubmaps cache;
  if (cache.maps.size() >= n) return cache;
  cache = TankSubmaps{};
  const config::Config c = Defaults();
  hal::sim::SimHal simhal(Tank(), hal::sim::SimOptionsFromConfig(c));
  hal::LatestTruth truth;
  simhal.SetTruthSink(&truth);
  hal::Trajectory lawn, perim;
  (void)hal::sim::MakeSurvey("lawnmower", Tank(), 0.3, lawn);
  (void)hal::sim::MakeSurvey("perimeter", Tank(), 0.3, perim);
  std::uint32_t loops = 0;
  hal::SensorSample s;
  std::uint32_t in_submap = 0;
  geometry::Pose3 base_inv;
  while (cache.maps.size() < n || in_submap != 0) {
    if (simhal.CurrentStatus().idle) {
      hal::Trajectory t = (loops % 2 == 0) ? lawn : perim;
      t.id = ++loops;
      (void)static_cast<hal::CommandSink&>(simhal).Send(t);
    }
    (void)simhal.Next(s, 0);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr) continue;
    const geometry::Pose3 vehicle = hal::ToPose3(truth.Scan().vehicle);
    if (in_submap == 0) {
      cache.maps.push_back(std::make_unique<mapping::OwnedSubmapMap>(
          c.map.voxel_resolution_m, mapping::SubmapMapCapacityFromConfig(c)));
      cache.bases.push_back(vehicle);
      base_inv = vehicle.Inverse();
    }
    const geometry::Pose3 sonar = base_inv * vehicle * hal::MountPose(scan->fan);
    cache.maps.back()->InsertScan(*scan, sonar);
    cache.maps.back()->InsertVehicle(base_inv * vehicle, Eigen::Vector3d(0.9, 0.6, 0.5));
    if (cache.maps.size() == 1) {
      cache.scans.push_back(*scan);
      cache.scan_sonar_poses.push_back(sonar);
    }
    in_submap = (in_submap + 1) % static_cast<std::uint32_t>(c.capacities.scans_per_submap);
  }
  return cache;
}

// The per-scan path: a scan recorded into its submap map (a copy, no allocation).
void BM_RecordScan(benchmark::State& state) {
  const TankSubmaps& t = Submaps(1);
  mapping::OwnedSubmapMap map(0.15, mapping::SubmapMapCapacityFromConfig(Defaults()));
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(map.InsertScan(t.scans[k], t.scan_sonar_poses[k]));
    if (++k == t.scans.size()) {
      k = 0;
      state.PauseTiming();
      map.Clear();
      state.ResumeTiming();
    }
  }
}
BENCHMARK(BM_RecordScan)->Name("maps/record_96_beam_scan")->Unit(benchmark::kMicrosecond);

// Ray insertion into the global grid at the submap's pose: one iteration fuses a whole
// 100-scan submap (its scans only) into an empty grid; per_scan is the time per scan.
void BM_InsertScan(benchmark::State& state) {
  const TankSubmaps& t = Submaps(1);
  const config::Config c = Defaults();
  const mapping::GlobalMapOptions o = mapping::MapOptionsFromConfig(c, Tank().start_position);
  std::vector<std::byte> memory(mapping::GlobalMap::RequiredBytes(o));
  alloc::Arena arena(memory);
  mapping::GlobalMap global;
  if (!global.Init(arena, o).ok()) state.SkipWithError("init");
  mapping::OwnedSubmapMap map(0.15, mapping::SubmapMapCapacityFromConfig(c));
  for (std::size_t k = 0; k < t.scans.size(); ++k)
    (void)map.InsertScan(t.scans[k], t.scan_sonar_poses[k]);
  for (auto _ : state) {
    global.Fuse(0, map, t.bases[0]);
    state.PauseTiming();
    global.Remove(0, map);
    state.ResumeTiming();
  }
  const auto scans = static_cast<double>(map.Scans());
  state.counters["per_scan"] = benchmark::Counter(
      scans, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  const double fused_scans = scans * static_cast<double>(state.iterations());
  state.counters["voxels_per_scan"] =
      static_cast<double>(global.Stats().voxels_added) / fused_scans;
  state.counters["ray_steps_per_scan"] =
      static_cast<double>(global.Stats().ray_voxels) / fused_scans;
}
BENCHMARK(BM_InsertScan)->Name("maps/insert_100_scans_96_beams")->Unit(benchmark::kMillisecond);

// Ray insertion of one scan into the submap's own OctoMap (OctoMap's computeRayKeys/updateNode).
void BM_InsertScanOctoMap(benchmark::State& state) {
  const TankSubmaps& t = Submaps(1);
  mapping::OwnedSubmapMap map(0.15, mapping::SubmapMapCapacityFromConfig(Defaults()));
  std::size_t k = 0;
  for (auto _ : state) {
    state.PauseTiming();
    (void)map.InsertScan(t.scans[k], t.scan_sonar_poses[k]);
    state.ResumeTiming();
    benchmark::DoNotOptimize(map.Tree().size());
    if (++k == t.scans.size()) {
      k = 0;
      state.PauseTiming();
      map.Clear();
      state.ResumeTiming();
    }
  }
  state.counters["beams"] = 96;
}
BENCHMARK(BM_InsertScanOctoMap)
    ->Name("maps/octomap_insert_96_beam_scan")
    ->Unit(benchmark::kMicrosecond);

// Every submap's pose moves (a loop closure): take each out and fuse it again.
// The first n tank submaps fused at their true poses into a global map of the default volume.
struct FusedTank {
  config::Config c = Defaults();
  std::vector<std::byte> memory;
  alloc::Arena arena;
  mapping::GlobalMap map;
  FusedTank(benchmark::State& state, std::size_t n) {
    c.capacities.max_submaps = 200;
    const mapping::GlobalMapOptions o = mapping::MapOptionsFromConfig(c, Tank().start_position);
    memory.resize(mapping::GlobalMap::RequiredBytes(o));
    arena.Init(memory);
    if (!map.Init(arena, o).ok()) state.SkipWithError("init");
    const TankSubmaps& t = Submaps(n);
    for (std::uint32_t i = 0; i < n; ++i) map.Fuse(i, *t.maps[i], t.bases[i]);
  }
  // Moves the first `moving` submaps by `shift` in x, in one batch.
  void Move(std::size_t moving, double shift, std::vector<mapping::SubmapAt>& batch) {
    const TankSubmaps& t = Submaps(moving);
    batch.resize(moving);
    for (std::uint32_t i = 0; i < moving; ++i) {
      batch[i] = {i, t.maps[i].get(), t.bases[i]};
      batch[i].pose.t.x() += shift;
    }
    map.FuseAll(batch, c.map.refusion_tolerance_m, c.map.refusion_tolerance_rad);
  }
};

void BM_Refuse(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  FusedTank f(state, n);
  std::vector<mapping::SubmapAt> batch;
  double shift = 0;
  for (auto _ : state) {
    shift = shift > 0 ? -0.1 : 0.1;  // twice map.refusion_tolerance_m: every submap re-fuses
    f.Move(n, shift, batch);
  }
  state.counters["submaps"] = static_cast<double>(n);
  state.counters["refusions_per_iteration"] =
      static_cast<double>(f.map.Stats().refusions) / static_cast<double>(state.iterations());
  state.counters["known_voxels"] = static_cast<double>(f.map.Counts().known);
  state.counters["rebuilds"] = static_cast<double>(f.map.Stats().rebuilds);
}
BENCHMARK(BM_Refuse)
    ->Name("maps/refuse_all_moved")
    ->Arg(25)
    ->Arg(100)
    ->Unit(benchmark::kMillisecond);

// One of n submaps moves (a small loop closure): taken out and fused again in place.
void BM_RefuseOne(benchmark::State& state) {
  FusedTank f(state, static_cast<std::size_t>(state.range(0)));
  std::vector<mapping::SubmapAt> batch;
  double shift = 0;
  for (auto _ : state) {
    shift = shift > 0 ? -0.1 : 0.1;
    f.Move(1, shift, batch);
  }
  state.counters["rebuilds"] = static_cast<double>(f.map.Stats().rebuilds);
}
BENCHMARK(BM_RefuseOne)->Name("maps/refuse_one_moved")->Arg(25)->Unit(benchmark::kMillisecond);

// A half-explored tank: 12 submaps (about half of the paper's 25) fused at their true poses.
struct Planning {
  config::Config c = Defaults();
  mapping::GlobalMapOptions mo;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  mapping::GlobalMap map;
  planning::CollisionChecker cc;
  planning::NbvPlanner planner;
  planning::PlanPose start;
  explicit Planning(std::size_t submaps)
      : mo(mapping::MapOptionsFromConfig(c, Tank().start_position)),
        cc(Eigen::Vector3d(c.planner.vehicle_box_m[0], c.planner.vehicle_box_m[1],
                           c.planner.vehicle_box_m[2])) {
    const planning::NbvOptions no = planning::NbvOptionsFromConfig(c);
    memory.resize(mapping::GlobalMap::RequiredBytes(mo) +
                  planning::NbvPlanner::RequiredBytes(no, mapping::GlobalMap::CellCount(mo)) +
                  4096);
    arena.Init(memory);
    (void)map.Init(arena, mo);
    const TankSubmaps& t = Submaps(submaps);
    for (std::uint32_t i = 0; i < submaps; ++i) map.Fuse(i, *t.maps[i], t.bases[i]);
    cc.Update(map);
    (void)planner.Init(arena, no, map);
    start.position = t.bases[submaps - 1].t;
    start.yaw_rad = 0;
  }
};

void BM_NbvCall(benchmark::State& state) {
  Planning p(12);
  planning::NbvStep step;
  for (auto _ : state) {
    state.PauseTiming();
    Planning fresh(12);
    state.ResumeTiming();
    step = fresh.planner.Plan(fresh.start, fresh.cc);
    benchmark::DoNotOptimize(step);
  }
  state.counters["observed_fraction"] = p.map.Counts().ObservedFraction();
  state.counters["nodes"] = static_cast<double>(step.nodes);
  state.counters["best_value"] = step.best_value;
}
BENCHMARK(BM_NbvCall)
    ->Name("planner/nbv_call_half_explored_tank")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(10);

// Algorithm 1's revisit evaluation for 3 candidates: path along the cached tree, and its gain.
void BM_Revisit(benchmark::State& state) {
  Planning p(12);
  // A tree cached over 20 planning calls from the same pose (about 600 nodes).
  for (int i = 0; i < 20; ++i) (void)p.planner.Plan(p.start, p.cc);
  // Candidates: three far tree nodes (by path length), as the revisit poses of submaps the tree
  // passed near.
  std::vector<planning::PlanPose> candidates;
  std::vector<std::size_t> order(p.planner.Nodes().size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return p.planner.Nodes()[a].cost > p.planner.Nodes()[b].cost;
  });
  for (std::size_t k = 0; k < 3 && k * 7 < order.size(); ++k)
    candidates.push_back(p.planner.Nodes()[order[k * 7]].pose);
  std::vector<std::byte> mem(64 * sizeof(planning::PlanPose) + 64);
  alloc::Arena arena(mem);
  alloc::FixedVector<planning::PlanPose> path;
  (void)path.Init(arena, 64);
  int ok = 0;
  for (auto _ : state) {
    ok = 0;
    for (const planning::PlanPose& candidate : candidates) {
      int edges = 0;
      if (p.planner.RevisitPath(candidate, p.cc, path, &edges).ok()) {
        ++ok;
        benchmark::DoNotOptimize(
            p.planner.PathGain(std::span<const planning::PlanPose>(path.data(), path.size())));
      }
    }
  }
  state.counters["reachable_candidates"] = ok;
  state.counters["tree_nodes"] = static_cast<double>(p.planner.Nodes().size());
}
BENCHMARK(BM_Revisit)->Name("planner/revisit_3_candidates")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace glossy
