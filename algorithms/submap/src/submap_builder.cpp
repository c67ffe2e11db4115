// SPDX-License-Identifier: MIT
#include "submap/submap_builder.hpp"

#include <cmath>

#include "hal/sonar_geometry.hpp"

namespace glossy::submap {

std::size_t SubmapBuilder::RequiredBytes(std::size_t scans_per_submap, std::size_t beams) noexcept {
  return (scans_per_submap * beams + scans_per_submap) * sizeof(Eigen::Vector3f) +
         scans_per_submap * sizeof(std::uint32_t) + 2 * alignof(Eigen::Vector3f) +
         alignof(std::uint32_t);
}

Status SubmapBuilder::Init(alloc::Arena& arena, std::size_t scans_per_submap, std::size_t beams,
                           Anchor anchor) {
  scans_per_submap_ = scans_per_submap;
  anchor_scan_ = anchor == Anchor::kMiddle ? scans_per_submap / 2 : 0;
  GLOSSY_RETURN_IF_ERROR(submap_.points.Init(arena, scans_per_submap * beams));
  GLOSSY_RETURN_IF_ERROR(submap_.origins.Init(arena, scans_per_submap));
  return submap_.scan_ends.Init(arena, scans_per_submap);
}

bool SubmapBuilder::AddScan(const hal::SonarScan& scan, const geometry::Pose3& vehicle) noexcept {
  if (start_new_) {
    submap_.index = closed_;
    submap_.base_stamp_us = scan.stamp_us;
    submap_.base_pose = vehicle;
    submap_.first_in_base = geometry::Pose3{};
    submap_.scans = 0;
    submap_.points.Clear();
    submap_.origins.Clear();
    submap_.scan_ends.Clear();
    submap_.mean_origin.setZero();
    base_inverse_ = vehicle.Inverse();
    start_new_ = false;
  }
  if (submap_.scans == anchor_scan_) {
    anchor_vehicle_ = vehicle;
    anchor_stamp_us_ = scan.stamp_us;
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
  (void)submap_.scan_ends.PushBack(static_cast<std::uint32_t>(submap_.points.size()));
  ++submap_.scans;
  submap_.mean_origin += (origin - submap_.mean_origin) / static_cast<float>(submap_.scans);
  if (submap_.scans >= scans_per_submap_) {
    if (anchor_scan_ != 0) Rebase();
    ++closed_;
    start_new_ = true;
    return true;
  }
  return false;
}

void SubmapBuilder::Rebase() noexcept {
  // x_first⁻¹ x_anchor is the anchor in the first scan's frame; its inverse maps points there
  // into the anchor's frame.
  const geometry::Pose3 first_in_anchor = anchor_vehicle_.Inverse() * submap_.base_pose;
  const Eigen::Matrix3f R = first_in_anchor.R.cast<float>();
  const Eigen::Vector3f t = first_in_anchor.t.cast<float>();
  for (Eigen::Vector3f& p : submap_.points) p = R * p + t;
  for (Eigen::Vector3f& o : submap_.origins) o = R * o + t;
  submap_.mean_origin = R * submap_.mean_origin + t;
  submap_.base_pose = anchor_vehicle_;
  submap_.base_stamp_us = anchor_stamp_us_;
  submap_.first_in_base = first_in_anchor;
}

}  // namespace glossy::submap
