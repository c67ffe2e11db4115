// SPDX-License-Identifier: MIT
#include "submap/submap_builder.hpp"

#include <cmath>

#include "hal/sonar_geometry.hpp"

namespace glossy::submap {

std::size_t SubmapBuilder::RequiredBytes(std::size_t scans_per_submap, std::size_t beams) noexcept {
  return (scans_per_submap * beams + scans_per_submap) * sizeof(Eigen::Vector3f) +
         2 * alignof(Eigen::Vector3f);
}

Status SubmapBuilder::Init(alloc::Arena& arena, std::size_t scans_per_submap, std::size_t beams) {
  scans_per_submap_ = scans_per_submap;
  GLOSSY_RETURN_IF_ERROR(submap_.points.Init(arena, scans_per_submap * beams));
  return submap_.origins.Init(arena, scans_per_submap);
}

bool SubmapBuilder::AddScan(const hal::SonarScan& scan, const geometry::Pose3& vehicle) noexcept {
  if (start_new_) {
    submap_.index = closed_;
    submap_.base_stamp_us = scan.stamp_us;
    submap_.base_pose = vehicle;
    submap_.scans = 0;
    submap_.points.Clear();
    submap_.origins.Clear();
    submap_.mean_origin.setZero();
    base_inverse_ = vehicle.Inverse();
    start_new_ = false;
  }
  // Sonar frame in the base frame.
  const geometry::Pose3 sonar = base_inverse_ * vehicle * hal::MountPose(scan.fan);
  const Eigen::Vector3f origin = sonar.t.cast<float>();
  (void)submap_.origins.PushBack(origin);
  const int n = scan.fan.beam_count <= hal::kMaxBeams ? scan.fan.beam_count : hal::kMaxBeams;
  for (int i = 0; i < n; ++i) {
    const float r = scan.range_m[static_cast<std::size_t>(i)];
    if (r == hal::SonarScan::kNoReturn) continue;
    const Eigen::Vector3d p =
        sonar.Transform(static_cast<double>(r) * hal::BeamDirection(scan.fan, i));
    if (!submap_.points.PushBack(p.cast<float>())) ++dropped_;
  }
  ++submap_.scans;
  submap_.mean_origin += (origin - submap_.mean_origin) / static_cast<float>(submap_.scans);
  if (submap_.scans >= scans_per_submap_) {
    ++closed_;
    start_new_ = true;
    return true;
  }
  return false;
}

}  // namespace glossy::submap
