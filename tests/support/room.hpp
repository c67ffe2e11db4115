// SPDX-License-Identifier: MIT
// The known free room of the planning and policy tests: a closed 6 × 6 × 3 m room (surface at
// z = 0, floor at z = 3), a line-sonar fan like the paper's, and the map volume around it.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <numbers>
#include <vector>

#include "hal/messages.hpp"
#include "hal/sim/world.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"
#include "planning/collision.hpp"

namespace glossy::testing {

/// The room as a world (six planes).
inline const hal::sim::World& Room() {
  static const hal::sim::World w = [] {
    hal::sim::World world;
    const Status s = hal::sim::ParseWorld(R"({"bounds": {"min": [-4, -4, -0.5], "max": [4, 4, 3.5]},
        "start": {"position": [0, 0, 1.5]},
        "objects": [
          {"type": "plane", "point": [3, 0, 0], "normal": [-1, 0, 0]},
          {"type": "plane", "point": [-3, 0, 0], "normal": [1, 0, 0]},
          {"type": "plane", "point": [0, 3, 0], "normal": [0, -1, 0]},
          {"type": "plane", "point": [0, -3, 0], "normal": [0, 1, 0]},
          {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]},
          {"type": "plane", "point": [0, 0, 3], "normal": [0, 0, -1]}]})",
                                          "room", ".", world);
    EXPECT_TRUE(s.ok()) << s.c_str();
    return world;
  }();
  return w;
}

/// The paper's profiling sonar (96 beams over 29°, 1° across, 0.3–8 m) pitched by `pitch_deg`.
inline hal::SonarFan RoomFan(double pitch_deg = -10) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  hal::SonarFan f;
  f.beam_count = 96;
  f.fov_rad = 29 * kDeg;
  f.beam_width_rad = 1 * kDeg;
  f.min_range_m = 0.3;
  f.max_range_m = 8.0;
  f.mount = {0.5, 0, 0.2, 0, pitch_deg * kDeg, 0};
  return f;
}

/// The map volume around the room, with a 3 × 3 × 2.5 m initial free space at its centre.
inline mapping::GlobalMapOptions RoomMap() {
  mapping::GlobalMapOptions o;
  o.volume_min_m = Eigen::Vector3d(-3.3, -3.3, -0.3);
  o.volume_max_m = Eigen::Vector3d(3.3, 3.3, 3.3);
  o.resolution_m = 0.15;
  o.initial_free_center_m = Eigen::Vector3d(0, 0, 1.5);
  o.initial_free_size_m = Eigen::Vector3d(3, 3, 2.5);
  o.max_submaps = 400;
  return o;
}

/// A submap map (base frame = world) of `world` ray-cast with `fan` from each vehicle pose, with
/// the vehicle's box (0.9 × 0.6 × 0.5 m) observed free at each pose: the vehicle was there.
inline std::unique_ptr<mapping::OwnedSubmapMap> CastSubmap(
    const hal::sim::World& world, const std::vector<planning::PlanPose>& poses,
    const hal::SonarFan& fan) {
  auto m = std::make_unique<mapping::OwnedSubmapMap>(
      0.15, mapping::SubmapMapCapacity{2 * poses.size(), poses.size() * hal::kMaxBeams});
  for (const planning::PlanPose& p : poses) {
    hal::SonarScan scan;
    scan.fan = fan;
    const geometry::Pose3 vehicle{geometry::FromEulerZYX(0, 0, p.yaw_rad), p.position};
    const geometry::Pose3 sonar = vehicle * hal::MountPose(fan);
    for (int i = 0; i < fan.beam_count; ++i) {
      hal::sim::RayHit hit;
      const Eigen::Vector3d d = sonar.R * hal::BeamDirection(fan, i);
      scan.range_m[static_cast<std::size_t>(i)] =
          world.Cast(sonar.t, d, fan.max_range_m, hit) ? static_cast<float>(hit.distance_m) : 0.0F;
    }
    m->InsertScan(scan, sonar);
    m->InsertVehicle(vehicle, Eigen::Vector3d(0.9, 0.6, 0.5));
  }
  return m;
}

}  // namespace glossy::testing
