// SPDX-License-Identifier: MIT
#include "hal/sim/surveys.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "io/file.hpp"
#include "io/json.hpp"

namespace glossy::hal::sim {
namespace {

// Free horizontal distance from `p` along yaw `a` (capped by the bounds).
double FreeDistance(const World& w, const Vec3& p, double a) {
  const Vec3 dir(std::cos(a), std::sin(a), 0);
  RayHit hit;
  double limit = 1e9;
  for (int k = 0; k < 2; ++k) {
    if (std::fabs(dir[k]) < 1e-12) continue;
    const double bound = dir[k] > 0 ? w.bounds_max[k] : w.bounds_min[k];
    limit = std::min(limit, (bound - p[k]) / dir[k]);
  }
  return w.Cast(p, dir, limit, hit) ? hit.distance_m : limit;
}

// Fastest survey speed accepted (m/s). The vehicle's own limits (hal.sim.max_velocity_mps)
// clamp further; anything above this is a mistake in the file, not a plan.
constexpr double kMaxSurveySpeed_mps = 5.0;

Status FromFile(const std::string& path, const World& world, double speed, hal::Trajectory& out) {
  Result<std::string> text = io::ReadRegularFile(path, io::kMaxJsonFileBytes, "survey");
  if (!text.ok()) return text.status();
  Result<nlohmann::json> parsed = io::ParseJson(*text, path);
  if (!parsed.ok()) return parsed.status();
  const nlohmann::json& j = *parsed;
  if (!j.is_object())
    return Status::Error(ErrorCode::kParseError, "%s: the top level must be a JSON object",
                         path.c_str());
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "speed_mps" && it.key() != "waypoints") {
      return Status::Error(ErrorCode::kParseError,
                           "%s: %s: unknown key (a survey has speed_mps and waypoints)",
                           path.c_str(), io::Abbreviate(it.key()).c_str());
    }
  }
  if (auto s = j.find("speed_mps"); s != j.end()) {
    if (!s->is_number() || !(s->get<double>() > 0) || !(s->get<double>() <= kMaxSurveySpeed_mps)) {
      return Status::Error(ErrorCode::kParseError, "%s: speed_mps: must be a number in (0, %g]",
                           path.c_str(), kMaxSurveySpeed_mps);
    }
    speed = s->get<double>();
  }
  auto w = j.find("waypoints");
  if (w == j.end() || !w->is_array() || w->empty() || w->size() > hal::kMaxWaypoints) {
    return Status::Error(ErrorCode::kParseError, "%s: waypoints: must be an array of 1..%d entries",
                         path.c_str(), hal::kMaxWaypoints);
  }
  out = {};
  for (std::size_t i = 0; i < w->size(); ++i) {
    const auto& e = (*w)[i];
    bool ok = e.is_array() && e.size() == 4;
    for (std::size_t k = 0; ok && k < 4; ++k)
      ok = e[k].is_number() && std::isfinite(e[k].get<double>());
    if (!ok) {
      return Status::Error(ErrorCode::kParseError,
                           "%s: waypoints[%zu]: must be [x, y, z, yaw_deg] (finite numbers)",
                           path.c_str(), i);
    }
    const Vec3 q(e[0].get<double>(), e[1].get<double>(), e[2].get<double>());
    if (!(q.array() >= world.bounds_min.array()).all() ||
        !(q.array() <= world.bounds_max.array()).all()) {
      return Status::Error(ErrorCode::kOutOfRange,
                           "%s: waypoints[%zu]: [%g, %g, %g] lies outside the world's bounds",
                           path.c_str(), i, q.x(), q.y(), q.z());
    }
    const double yaw_deg = e[3].get<double>();
    if (!(std::fabs(yaw_deg) <= 3600)) {
      return Status::Error(ErrorCode::kOutOfRange,
                           "%s: waypoints[%zu]: yaw_deg %g must lie within +-3600", path.c_str(), i,
                           yaw_deg);
    }
    out.waypoints[i] = {q.x(), q.y(), q.z(),
                        std::remainder(yaw_deg * std::numbers::pi / 180.0, 2 * std::numbers::pi),
                        speed};
  }
  out.count = static_cast<std::uint16_t>(w->size());
  return Status::Ok();
}

}  // namespace

Status MakeSurvey(const std::string& name, const World& world, double speed_mps,
                  hal::Trajectory& out, double standoff_m, double row_spacing_m) {
  const Vec3 p = world.start_position;
  if (name == "perimeter") {
    // Probe every waypoint's own direction and the ones halfway between (48 rays).
    double r = 1e9;
    for (int k = 0; k < 48; ++k) {
      r = std::min(r, FreeDistance(world, p, world.start_yaw_rad + k * std::numbers::pi / 24));
    }
    r -= standoff_m;
    if (r < 0.3) {
      return Status::Error(ErrorCode::kFailedPrecondition,
                           "perimeter survey: only %.2f m of free space around the start",
                           r + standoff_m);
    }
    out = {};
    constexpr int kPoints = 24;
    for (int k = 0; k <= kPoints; ++k) {
      const double a = world.start_yaw_rad + 2 * std::numbers::pi * k / kPoints;
      out.waypoints[static_cast<std::size_t>(k)] = {
          p.x() + r * std::cos(a), p.y() + r * std::sin(a), p.z(),
          std::remainder(a, 2 * std::numbers::pi), speed_mps};
    }
    out.count = kPoints + 1;
    return Status::Ok();
  }
  if (name == "lawnmower") {
    const double x_lo = p.x() - FreeDistance(world, p, std::numbers::pi) + standoff_m;
    const double x_hi = p.x() + FreeDistance(world, p, 0) - standoff_m;
    const double y_lo = p.y() - FreeDistance(world, p, -std::numbers::pi / 2) + standoff_m;
    const double y_hi = p.y() + FreeDistance(world, p, std::numbers::pi / 2) - standoff_m;
    if (x_hi - x_lo < 0.5 || y_hi - y_lo < 0.5) {
      return Status::Error(ErrorCode::kFailedPrecondition,
                           "lawnmower survey: too little free space");
    }
    out = {};
    int n = 0;
    for (double y = y_lo; y <= y_hi + 1e-9 && n + 2 <= hal::kMaxWaypoints; y += row_spacing_m) {
      const bool forward = (n / 2) % 2 == 0;
      const double a = forward ? x_lo : x_hi, b = forward ? x_hi : x_lo;
      const double yaw = forward ? 0.0 : std::numbers::pi;
      out.waypoints[static_cast<std::size_t>(n++)] = {a, y, p.z(), yaw, speed_mps};
      out.waypoints[static_cast<std::size_t>(n++)] = {b, y, p.z(), yaw, speed_mps};
    }
    out.count = static_cast<std::uint16_t>(n);
    return Status::Ok();
  }
  return FromFile(name, world, speed_mps, out);
}

}  // namespace glossy::hal::sim
