// SPDX-License-Identifier: MIT
#include "planning/collision.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

#include "geometry/se3.hpp"

namespace glossy::planning {

struct CollisionChecker::Fcl {
  std::shared_ptr<const octomap::OcTree> octomap;
  std::shared_ptr<fcl::OcTree<double>> tree;
  std::unique_ptr<fcl::CollisionObject<double>> map_object;
  std::shared_ptr<fcl::Box<double>> box;
  std::unique_ptr<fcl::CollisionObject<double>> vehicle;
  // Kept between queries and cleared: a fresh result would allocate its contact list at every
  // colliding pose; clearing keeps the vector's capacity.
  fcl::CollisionRequest<double> request;
  fcl::CollisionResult<double> result;
};

PlanPose Interpolate(const PlanPose& a, const PlanPose& b, double s) noexcept {
  PlanPose p;
  p.position = a.position + s * (b.position - a.position);
  p.yaw_rad = geometry::WrapAngle(a.yaw_rad + s * geometry::WrapAngle(b.yaw_rad - a.yaw_rad));
  return p;
}

CollisionChecker::CollisionChecker(const Eigen::Vector3d& size_m) : size_(size_m), fcl_(new Fcl) {
  fcl_->box = std::make_shared<fcl::Box<double>>(size_m.x(), size_m.y(), size_m.z());
  fcl_->vehicle = std::make_unique<fcl::CollisionObject<double>>(fcl_->box);
}

CollisionChecker::~CollisionChecker() = default;

void CollisionChecker::Update(mapping::GlobalMap& map) {
  map_ = &map;
  fcl_->octomap = map.Octree();
  fcl_->tree = std::make_shared<fcl::OcTree<double>>(fcl_->octomap);
  fcl_->map_object = std::make_unique<fcl::CollisionObject<double>>(fcl_->tree);
}

Blocked CollisionChecker::CheckPose(const PlanPose& pose) noexcept {
  ++stats_.pose_checks;
  if (map_ == nullptr) return Blocked::kUnknown;
  const Eigen::Matrix3d R = geometry::FromEulerZYX(0, 0, pose.yaw_rad);
  // Occupied space first: FCL, the box against the map's OcTree.
  if (fcl_->map_object != nullptr) {
    fcl_->vehicle->setTransform(R, pose.position);
    fcl_->vehicle->computeAABB();
    fcl_->result.clear();
    ++stats_.fcl_queries;
    fcl::collide(fcl_->vehicle.get(), fcl_->map_object.get(), fcl_->request, fcl_->result);
    if (fcl_->result.isCollision()) {
      ++stats_.occupied_hits;
      return Blocked::kOccupied;
    }
  }
  // Unknown space: every voxel of the box's axis-aligned bound must be observed, or lie in the
  // initial free space.
  const double res = map_->Resolution();
  const Eigen::Vector3d half = R.cwiseAbs() * (0.5 * size_);
  const Eigen::Vector3i lo = ((pose.position - half) / res).array().floor().cast<int>();
  const Eigen::Vector3i hi = ((pose.position + half) / res).array().floor().cast<int>();
  for (int z = lo.z(); z <= hi.z(); ++z) {
    for (int y = lo.y(); y <= hi.y(); ++y) {
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const Eigen::Vector3d p = (Eigen::Vector3d(x, y, z).array() + 0.5) * res;
        std::size_t index = 0;
        if (!map_->Index(p, index)) return Blocked::kOutOfVolume;
        if (map_->Observed(index) == mapping::Occupancy::kUnknown &&
            !map_->InInitialFreeSpace(map_->Center(index))) {
          ++stats_.unknown_hits;
          return Blocked::kUnknown;
        }
      }
    }
  }
  return Blocked::kNo;
}

Blocked CollisionChecker::CheckEdge(const PlanPose& a, const PlanPose& b) noexcept {
  const double res = map_ != nullptr ? map_->Resolution() : 0.15;
  const double length = (b.position - a.position).norm();
  // Heading changes sweep the box's corners too: sample by the farther of both motions.
  const double corner = 0.5 * size_.head<2>().norm();
  const double sweep = length + corner * std::fabs(geometry::WrapAngle(b.yaw_rad - a.yaw_rad));
  const int steps = std::max(1, static_cast<int>(std::ceil(sweep / (0.5 * res))));
  for (int i = 0; i <= steps; ++i) {
    const Blocked r = CheckPose(Interpolate(a, b, static_cast<double>(i) / steps));
    if (r != Blocked::kNo) return r;
  }
  return Blocked::kNo;
}

}  // namespace glossy::planning
