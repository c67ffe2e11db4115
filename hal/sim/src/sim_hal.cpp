// SPDX-License-Identifier: MIT
#include "hal/sim/sim_hal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "geometry/se3.hpp"
#include "hal/from_config.hpp"
#include "hal/sonar_geometry.hpp"

namespace glossy::hal::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Mat3 Rz(double yaw) { return geometry::FromEulerZYX(0, 0, yaw); }

double Clamp(double v, double limit) { return std::clamp(v, -limit, limit); }

}  // namespace

NoiseModel Calibrate(const config::Vec3& xyh_variance, const config::Vec3& zpr_variance,
                     double submap_duration_s, double dvl_rate_hz, double bias_fraction,
                     double yaw_white_fraction, config::SimDrift drift,
                     std::uint32_t scans_per_submap) {
  NoiseModel n;
  const double T = submap_duration_s;
  // x and y share one isotropic model; Ψ's x and y entries are equal in Table III (use the mean).
  const double psi_xy = 0.5 * (xyh_variance[0] + xyh_variance[1]);
  const double psi_h = xyh_variance[2];
  n.yaw_white_sigma_rad = std::sqrt(0.5 * yaw_white_fraction * psi_h);
  if (drift == config::SimDrift::kPerSubmap) {
    // One step per submap carries all of Ψ: dead reckoning is exact within a submap, as the
    // paper's simulation assumes ("within a submap, there is limited local odometry drift").
    n.steps_every_scans = scans_per_submap;
    n.dvl_step_sigma_mps = std::sqrt(psi_xy) * dvl_rate_hz;
    n.yaw_step_sigma_rad = std::sqrt((1.0 - yaw_white_fraction) * psi_h);
  } else {
    n.dvl_bias_sigma_mps = std::sqrt(bias_fraction * psi_xy) / T;
    n.dvl_white_sigma_mps = std::sqrt((1.0 - bias_fraction) * psi_xy * dvl_rate_hz / T);
    n.yaw_walk_rad2_per_s = (1.0 - yaw_white_fraction) * psi_h / T;
  }
  n.depth_sigma_m = std::sqrt(zpr_variance[0]);
  n.pitch_sigma_rad = std::sqrt(zpr_variance[1]);
  n.roll_sigma_rad = std::sqrt(zpr_variance[2]);
  return n;
}

SimOptions SimOptionsFromConfig(const config::Config& c) {
  SimOptions o;
  const config::SimConfig& s = c.hal.sim;
  o.validation = hal::ValidationFromConfig(c);
  o.fan = hal::SonarFanFromConfig(c);
  o.physics_step_us = std::max<std::int64_t>(1, std::llround(1e6 / s.physics_rate_hz));
  // The vehicle's rates, on whole physics steps.
  const hal::SensorPeriods periods = hal::SensorPeriodsFromConfig(c, o.physics_step_us);
  o.dvl_period_us = periods.dvl_us;
  o.attitude_period_us = periods.attitude_us;
  o.depth_period_us = periods.depth_us;
  o.sonar_period_us = periods.sonar_us;
  o.status_period_us = periods.status_us;
  o.max_velocity_mps = Vec3(s.max_velocity_mps[0], s.max_velocity_mps[1], s.max_velocity_mps[2]);
  o.max_accel_mps2 = Vec3(s.max_accel_mps2[0], s.max_accel_mps2[1], s.max_accel_mps2[2]);
  o.max_yaw_rate_rps = s.max_yaw_rate_dps * kDeg;
  o.max_yaw_accel_rps2 = s.max_yaw_accel_dps2 * kDeg;
  o.default_speed_mps = s.default_speed_mps;
  o.collision_radius_m = s.collision_radius_m;
  const double submap_s = static_cast<double>(c.capacities.scans_per_submap) *
                          static_cast<double>(o.sonar_period_us) * 1e-6;
  o.noise = Calibrate(c.slam.odometry_xyh_variance, c.slam.absolute_zpr_variance, submap_s,
                      1e6 / static_cast<double>(o.dvl_period_us), s.dvl_bias_fraction,
                      s.yaw_white_fraction, s.drift_model,
                      static_cast<std::uint32_t>(c.capacities.scans_per_submap));
  o.noise.range_sigma_m = s.range_sigma_m;
  o.noise.dropout_probability = s.dropout_probability;
  o.seed = c.hal.seed;
  std::string error;  // checked when the configuration was loaded
  if (!config::ParseSimFaults(s.faults, o.faults, error)) o.faults = config::SimFaults{};
  return o;
}

SimHal::SimHal(const World& world, const SimOptions& options)
    : hal::SensorSource(options.validation), world_(world), options_(options), rng_(options.seed) {
  if (options_.fan.beam_count > hal::kMaxBeams) options_.fan.beam_count = hal::kMaxBeams;
  state_.position = world.start_position;
  state_.yaw_rad = world.start_yaw_rad;
  for (int a = 0; a < 3; ++a) dvl_bias_[a] = options_.noise.dvl_bias_sigma_mps * Gauss();
}

double SimHal::Uniform() noexcept {
  return static_cast<double>(rng_() >> 11) * (1.0 / 9007199254740992.0);
}

// Box–Muller on the engine's own bits, so the sequence does not depend on the standard
// library's distribution implementation.
double SimHal::Gauss() noexcept {
  double u = Uniform();
  while (u <= 0.0) u = Uniform();
  const double v = Uniform();
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
}

hal::PoseXyzRpy SimHal::TruePoseNow() const noexcept {
  return {state_.position.x(), state_.position.y(), state_.position.z(),
          state_.roll_rad,     state_.pitch_rad,    state_.yaw_rad};
}

void SimHal::Move(double dt) noexcept {
  Vec3 target = state_.position;
  double target_yaw = state_.yaw_rad;
  double speed = options_.default_speed_mps;
  if (holding_) {
    target = hold_position_;
    target_yaw = hold_yaw_;
  } else if (have_trajectory_) {
    const int idx = std::min<int>(static_cast<int>(status_.waypoint_index), trajectory_.count - 1);
    const hal::Waypoint& w = trajectory_.waypoints[static_cast<std::size_t>(idx)];
    target = Vec3(w.x_m, w.y_m, w.z_m);
    target_yaw = w.yaw_rad;
    if (w.speed_mps > 0) speed = w.speed_mps;
  }
  const Vec3 e = target - state_.position;
  const double dist = e.norm();
  Vec3 desired = Vec3::Zero();
  if (dist > 1e-9) desired = e / dist * std::min(speed, 0.5 * dist);
  desired = Rz(state_.yaw_rad).transpose() * desired;
  double scale = 1.0;
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(desired[a]) > options_.max_velocity_mps[a])
      scale = std::min(scale, options_.max_velocity_mps[a] / std::fabs(desired[a]));
  }
  desired *= scale;
  for (int a = 0; a < 3; ++a) {
    state_.velocity[a] += Clamp(desired[a] - state_.velocity[a], options_.max_accel_mps2[a] * dt);
  }
  const double yaw_err = geometry::WrapAngle(target_yaw - state_.yaw_rad);
  const double r_des = Clamp(0.8 * yaw_err, options_.max_yaw_rate_rps);
  state_.yaw_rate_rps += Clamp(r_des - state_.yaw_rate_rps, options_.max_yaw_accel_rps2 * dt);
  state_.yaw_rad = geometry::WrapAngle(state_.yaw_rad + state_.yaw_rate_rps * dt);

  const Vec3 step = Rz(state_.yaw_rad) * state_.velocity * dt;
  const double len = step.norm();
  bool blocked = false;
  if (len > 0) {
    RayHit hit;
    const Vec3 next = state_.position + step;
    blocked = world_.Cast(state_.position, step / len, len + options_.collision_radius_m, hit) ||
              !(next.array() > world_.bounds_min.array()).all() ||
              !(next.array() < world_.bounds_max.array()).all();
    ++rays_;
    // Clearance all round (a sphere of the collision radius, by 14 rays from the new position):
    // the motion ray alone would let the vehicle slide over the top of an obstacle.
    static const Vec3 kDirs[14] = {{1, 0, 0},
                                   {-1, 0, 0},
                                   {0, 1, 0},
                                   {0, -1, 0},
                                   {0, 0, 1},
                                   {0, 0, -1},
                                   Vec3(1, 1, 1).normalized(),
                                   Vec3(1, 1, -1).normalized(),
                                   Vec3(1, -1, 1).normalized(),
                                   Vec3(1, -1, -1).normalized(),
                                   Vec3(-1, 1, 1).normalized(),
                                   Vec3(-1, 1, -1).normalized(),
                                   Vec3(-1, -1, 1).normalized(),
                                   Vec3(-1, -1, -1).normalized()};
    for (int k = 0; k < 14 && !blocked && options_.collision_radius_m > 0; ++k) {
      ++rays_;
      // Only directions the step moves towards can close in on a surface.
      if (kDirs[k].dot(step) <= 0) continue;
      blocked = world_.Cast(next, kDirs[k], options_.collision_radius_m, hit);
    }
    if (!blocked) state_.position = next;
  }
  // One contact episode lasts until the vehicle has moved 0.1 m away from where it began (tiny
  // steps that slip by at the surface do not count as new collisions).
  if (blocked) {
    state_.velocity.setZero();
    if (!in_contact_) {
      ++status_.collisions;
      contact_point_ = state_.position;
    }
    in_contact_ = true;
  } else if (len > 0 && in_contact_ && (state_.position - contact_point_).norm() > 0.1) {
    in_contact_ = false;
  }
  // Time pressed against the surface: grows while blocked, holds while slipping within the
  // contact episode, and ends with it.
  if (!in_contact_)
    blocked_us_ = 0;
  else if (blocked)
    blocked_us_ += options_.physics_step_us;
  // A waypoint the vehicle cannot reach (inside or too close to a surface) is given up after
  // kGiveUpBlockedUs of contact, so that the trajectory ends and the status says so.
  if (have_trajectory_ && !status_.idle && blocked_us_ >= kGiveUpBlockedUs) {
    blocked_us_ = 0;
    ++status_.waypoints_abandoned;
    if (++status_.waypoint_index >= trajectory_.count) {
      status_.waypoint_index = trajectory_.count;
      status_.idle = true;
      // Hold where it stopped instead of pressing on towards the unreachable waypoint.
      holding_ = true;
      hold_position_ = state_.position;
      hold_yaw_ = state_.yaw_rad;
    }
  }
  status_.collision = in_contact_;
  const double t = static_cast<double>(time_us_) * 1e-6;
  state_.roll_rad = 0.3 * kDeg * std::sin(2 * std::numbers::pi * t / 7.0);
  state_.pitch_rad = 0.3 * kDeg * std::sin(2 * std::numbers::pi * t / 11.0);

  if (have_trajectory_ && !status_.idle && dist < 0.05 && std::fabs(yaw_err) < 2 * kDeg) {
    ++status_.waypoint_index;
    if (status_.waypoint_index >= trajectory_.count) {
      status_.waypoint_index = trajectory_.count;
      status_.idle = true;
    }
  }
}

void SimHal::Emit(const hal::SensorSample& s) noexcept {
  // At most one sample per stream per step (two when duplicated), so the ring never fills: a
  // refusal is a bug.
  const bool queued = pending_.TryPush(s);
  GLOSSY_ASSERT(queued, "SimHal pending queue overflow (capacity %zu)", pending_.capacity());
}

const config::SimFault* SimHal::Active(config::SimFaultKind kind) const noexcept {
  return config::ActiveFault(options_.faults, kind, static_cast<double>(time_us_) * 1e-6);
}

std::int64_t SimHal::JumpUs() const noexcept {
  const double t = static_cast<double>(time_us_) * 1e-6;
  std::int64_t jump = 0;
  for (std::size_t i = 0; i < options_.faults.count; ++i) {
    const config::SimFault& f = options_.faults.items[i];
    if (f.kind == config::SimFaultKind::kTimeJump && t >= f.start_s)
      jump += std::llround((f.magnitude > 0 ? f.magnitude : 5.0) * 1e6);
  }
  return jump;
}

std::int64_t SimHal::Ordered(std::int64_t stamp, std::int64_t period_us,
                             std::uint32_t seq) const noexcept {
  if (Active(config::SimFaultKind::kOutOfOrder) == nullptr || seq % 2 == 0) return stamp;
  return stamp - 2 * period_us;  // before the previous sample of its stream
}

void SimHal::Send(const hal::SensorSample& s) noexcept {
  const hal::SensorSample* out = &s;
  hal::SensorSample bad;
  if (Active(config::SimFaultKind::kMalformed) != nullptr && MalformDue(s)) {
    bad = s;
    (void)Malform(bad, malformed_[static_cast<std::size_t>(hal::StreamOf(s))]++);
    out = &bad;
  }
  Emit(*out);
  if (Active(config::SimFaultKind::kDuplicate) != nullptr) Emit(*out);
  sent_[static_cast<std::size_t>(hal::StreamOf(s))] = true;
}

void SimHal::CastScan(hal::SonarScan& scan, hal::TrueScan& truth) noexcept {
  const hal::SonarFan& fan = options_.fan;
  scan.fan = fan;
  const Mat3 Rv = geometry::FromEulerZYX(state_.roll_rad, state_.pitch_rad, state_.yaw_rad);
  const geometry::Pose3 mount = hal::MountPose(fan);
  const Mat3 Rs = Rv * mount.R;
  const Vec3 origin = state_.position + Rv * mount.t;
  truth.beam_count = fan.beam_count;
  truth.vehicle = TruePoseNow();
  const int n = fan.beam_count;
  for (int i = 0; i < n; ++i) {
    const Vec3 dir = Rs * hal::BeamDirection(fan, i);
    RayHit hit;
    ++rays_;
    const auto k = static_cast<std::size_t>(i);
    scan.range_m[k] = hal::SonarScan::kNoReturn;
    scan.intensity[k] = 0;
    truth.hit[k] = 0;
    truth.point_m[3 * k] = truth.point_m[3 * k + 1] = truth.point_m[3 * k + 2] = 0;
    if (!world_.Cast(origin, dir, fan.max_range_m, hit) || hit.distance_m < fan.min_range_m) {
      continue;
    }
    truth.hit[k] = 1;
    const Vec3 p = origin + hit.distance_m * dir;
    truth.point_m[3 * k] = static_cast<float>(p.x());
    truth.point_m[3 * k + 1] = static_cast<float>(p.y());
    truth.point_m[3 * k + 2] = static_cast<float>(p.z());
    const double noisy = std::clamp(hit.distance_m + options_.noise.range_sigma_m * Gauss(),
                                    fan.min_range_m, fan.max_range_m);
    if (Uniform() < options_.noise.dropout_probability) {
      ++dropouts_;
      continue;
    }
    scan.range_m[k] = static_cast<float>(noisy);
    // Never exactly kNoReturn, and within the window after float rounding.
    scan.range_m[k] =
        std::clamp(scan.range_m[k], std::nextafter(static_cast<float>(fan.min_range_m), 1e9F),
                   std::nextafter(static_cast<float>(fan.max_range_m), 0.0F));
    scan.intensity[k] = static_cast<float>(std::fabs(hit.normal.dot(dir)));
  }
}

void SimHal::Step() noexcept {
  const double dt = static_cast<double>(options_.physics_step_us) * 1e-6;
  Move(dt);
  time_us_ += options_.physics_step_us;
  const std::int64_t stamp = Stamp() + JumpUs();
  using Kind = config::SimFaultKind;
  const NoiseModel& nz = options_.noise;
  const Mat3 Rv = geometry::FromEulerZYX(state_.roll_rad, state_.pitch_rad, state_.yaw_rad);
  auto next_seq = [&](hal::Stream s) { return seq_[static_cast<int>(s)]++; };

  if (time_us_ % options_.dvl_period_us == 0) {
    const double dts = static_cast<double>(options_.dvl_period_us) * 1e-6;
    const double phi = std::exp(-dts / nz.dvl_bias_tau_s);
    for (int a = 0; a < 3; ++a) {
      dvl_bias_[a] =
          phi * dvl_bias_[a] + nz.dvl_bias_sigma_mps * std::sqrt(1 - phi * phi) * Gauss();
    }
    const Vec3 v_body = Rv.transpose() * (Rz(state_.yaw_rad) * state_.velocity);
    hal::DvlSample d;
    d.stamp_us = stamp;
    d.seq = next_seq(hal::Stream::kDvl);
    d.vx_mps = v_body.x() + dvl_bias_.x() + nz.dvl_white_sigma_mps * Gauss();
    d.vy_mps = v_body.y() + dvl_bias_.y() + nz.dvl_white_sigma_mps * Gauss();
    d.vz_mps = v_body.z() + dvl_bias_.z() + nz.dvl_white_sigma_mps * Gauss();
    // Only after a locked sample one period earlier: dead reckoning integrates by trapezoid
    // from the previous sample, and after a gap a step would be multiplied by its length.
    const bool step = dvl_step_due_ && dvl_previous_locked_;
    if (step) {  // integrated over one DVL period: a step of σ_v / f_dvl
      d.vx_mps += nz.dvl_step_sigma_mps * Gauss();
      d.vy_mps += nz.dvl_step_sigma_mps * Gauss();
    }
    RayHit hit;
    ++rays_;
    d.bottom_lock = world_.Cast(state_.position, Rv.col(2), 30.0, hit);
    d.altitude_m = d.bottom_lock ? hit.distance_m : 0.0;
    if (Active(Kind::kDvlLostLock) != nullptr) {
      d.bottom_lock = false;  // a DVL without lock reports no velocity
      d.altitude_m = 0;
      d.vx_mps = d.vy_mps = d.vz_mps = 0;
    }
    d.stamp_us = Ordered(stamp, options_.dvl_period_us, d.seq);
    const bool sent = Active(Kind::kDvlDropout) == nullptr;
    if (sent) Send(d);
    // Dead reckoning integrates only locked velocities: a step on a sample without lock, or one
    // not sent, would be lost, so it waits for the next locked one.
    if (step && sent && d.bottom_lock) dvl_step_due_ = false;
    dvl_previous_locked_ = sent && d.bottom_lock;
  }
  if (time_us_ % options_.attitude_period_us == 0) {
    const double dts = static_cast<double>(options_.attitude_period_us) * 1e-6;
    yaw_drift_rad_ += std::sqrt(nz.yaw_walk_rad2_per_s * dts) * Gauss();
    if (yaw_step_due_) {
      yaw_drift_rad_ += nz.yaw_step_sigma_rad * Gauss();
      yaw_step_due_ = false;
    }
    const double t = static_cast<double>(time_us_) * 1e-6;
    hal::AttitudeSample a;
    a.stamp_us = stamp;
    a.seq = next_seq(hal::Stream::kAttitude);
    a.roll_rad = state_.roll_rad + nz.roll_sigma_rad * Gauss();
    a.pitch_rad = state_.pitch_rad + nz.pitch_sigma_rad * Gauss();
    a.yaw_rad =
        geometry::WrapAngle(state_.yaw_rad + yaw_drift_rad_ + nz.yaw_white_sigma_rad * Gauss());
    a.roll_rate_rps =
        0.3 * kDeg * (2 * std::numbers::pi / 7.0) * std::cos(2 * std::numbers::pi * t / 7.0) +
        nz.rate_sigma_rps * Gauss();
    a.pitch_rate_rps =
        0.3 * kDeg * (2 * std::numbers::pi / 11.0) * std::cos(2 * std::numbers::pi * t / 11.0) +
        nz.rate_sigma_rps * Gauss();
    a.yaw_rate_rps = state_.yaw_rate_rps + nz.rate_sigma_rps * Gauss();
    if (const config::SimFault* f = Active(Kind::kAhrsSpike); f != nullptr && a.seq % 10 == 0) {
      const double spike = (f->magnitude > 0 ? f->magnitude : 30.0) * kDeg;
      a.yaw_rad = geometry::WrapAngle(a.yaw_rad + spike);
      a.roll_rad += spike;
    }
    a.stamp_us = Ordered(stamp, options_.attitude_period_us, a.seq);
    Send(a);
    if (truth_ != nullptr) {
      hal::TruePose tp;
      tp.stamp_us = stamp;
      tp.pose = TruePoseNow();
      tp.u_mps = state_.velocity.x();
      tp.v_mps = state_.velocity.y();
      tp.w_mps = state_.velocity.z();
      truth_->OnTruePose(tp);
    }
  }
  if (time_us_ % options_.depth_period_us == 0) {
    hal::DepthSample d;
    d.stamp_us = stamp;
    d.seq = next_seq(hal::Stream::kDepth);
    d.pressure_pa =
        hal::PressureAtDepth(state_.position.z() + nz.depth_sigma_m * Gauss(), options_.validation);
    if (Active(Kind::kDepthFrozen) != nullptr && have_pressure_) {
      d.pressure_pa = last_pressure_pa_;  // stuck at its reading from before the fault
    } else {
      last_pressure_pa_ = d.pressure_pa;
      have_pressure_ = true;
    }
    d.stamp_us = Ordered(stamp, options_.depth_period_us, d.seq);
    Send(d);
  }
  if (time_us_ % options_.sonar_period_us == 0) {
    hal::SonarScan scan;
    hal::TrueScan truth;
    scan.stamp_us = truth.stamp_us = stamp;
    scan.seq = truth.seq = next_seq(hal::Stream::kSonar);
    CastScan(scan, truth);
    if (Active(Kind::kSonarBlackout) != nullptr) {
      // A blind sonar: no return, and so nothing true seen either.
      for (std::size_t k = 0; k < static_cast<std::size_t>(scan.fan.beam_count); ++k) {
        scan.range_m[k] = hal::SonarScan::kNoReturn;
        scan.intensity[k] = 0;
        truth.hit[k] = 0;
      }
    }
    scan.stamp_us = truth.stamp_us = Ordered(stamp, options_.sonar_period_us, scan.seq);
    Send(scan);
    if (truth_ != nullptr) truth_->OnTrueScan(truth);
    // Dead reckoning can place a scan once DVL, attitude and depth have each arrived; the
    // pipeline's submaps are runs of steps_every_scans such scans from the first one.
    const auto sent = [&](hal::Stream st) { return sent_[static_cast<std::size_t>(st)]; };
    if (nz.steps_every_scans > 0 && sent(hal::Stream::kDvl) && sent(hal::Stream::kAttitude) &&
        sent(hal::Stream::kDepth)) {
      const std::uint32_t next = ++scans_since_ready_ % nz.steps_every_scans;  // next's index
      if (next == 0) yaw_step_due_ = dvl_step_due_ = true;  // this was the submap's last scan
    }
  }
  if (time_us_ % options_.status_period_us == 0) {
    status_.stamp_us = stamp;
    status_.seq = next_seq(hal::Stream::kStatus);
    Send(status_);
  }
}

hal::NextResult SimHal::DoNext(hal::SensorSample& out, std::int64_t) noexcept {
  while (pending_.empty()) {
    if (options_.duration_us > 0 && time_us_ >= options_.duration_us) {
      return {hal::NextOutcome::kEndOfStream, {}};
    }
    Step();
  }
  out = pending_.Front();
  pending_.Pop();
  return {hal::NextOutcome::kSample, {}};
}

Status SimHal::DoSend(const hal::Trajectory& command) noexcept {
  holding_ = false;
  blocked_us_ = 0;
  in_contact_ = false;
  trajectory_ = command;
  have_trajectory_ = true;
  status_.trajectory_id = command.id;
  status_.waypoint_index = 0;
  status_.idle = false;
  return Status::Ok();
}

bool MalformDue(const hal::SensorSample& sample) noexcept {
  return std::visit([](const auto& v) { return v.seq % kMalformEvery == 0; }, sample);
}

hal::RejectReason Malform(hal::SensorSample& sample, std::uint64_t n) noexcept {
  using R = hal::RejectReason;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const bool even = n % 2 == 0;
  if (auto* d = std::get_if<hal::DvlSample>(&sample)) {
    d->vx_mps = even ? nan : 1000.0;
    return even ? R::kNonFinite : R::kOutOfRange;
  }
  if (auto* a = std::get_if<hal::AttitudeSample>(&sample)) {
    if (even) {
      a->roll_rad = nan;
    } else {
      a->yaw_rate_rps = 100.0;
    }
    return even ? R::kNonFinite : R::kOutOfRange;
  }
  if (auto* p = std::get_if<hal::DepthSample>(&sample)) {
    p->pressure_pa = even ? nan : -1.0;
    return even ? R::kNonFinite : R::kOutOfRange;
  }
  if (auto* sc = std::get_if<hal::SonarScan>(&sample)) {
    switch (n % 3) {
      case 0:
        sc->fan.beam_count = static_cast<std::uint16_t>(sc->fan.beam_count / 2);
        return R::kBadBeamCount;
      case 1:
        sc->range_m[0] = 1.0e6F;
        return R::kOutOfRange;
      default:
        sc->intensity[0] = std::numeric_limits<float>::quiet_NaN();
        return R::kNonFinite;
    }
  }
  auto& v = std::get<hal::VehicleStatus>(sample);
  v.collision = true;
  v.collisions = 0;
  return R::kOutOfRange;
}

}  // namespace glossy::hal::sim
