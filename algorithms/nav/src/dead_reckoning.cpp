// SPDX-License-Identifier: MIT
#include "nav/dead_reckoning.hpp"

#include <cmath>

namespace glossy::nav {

void DeadReckoning::OnAttitude(const hal::AttitudeSample& s) noexcept {
  const double dt = static_cast<double>(s.stamp_us - last_attitude_us_) * 1e-6;
  if (have_attitude_ && faults_.attitude_spike_rad > 0 && dt <= 1.0 && spikes_in_row_ < 4) {
    // Off from where the last attitude and its rates put this one (a turn is not a spike).
    const auto off = [&](double now, double last, double rate) {
      return std::fabs(geometry::WrapAngle(now - (last + rate * dt))) > faults_.attitude_spike_rad;
    };
    if (off(s.yaw_rad, yaw_, yaw_rate_) || off(s.roll_rad, roll_, roll_rate_) ||
        off(s.pitch_rad, pitch_, pitch_rate_)) {
      ++spikes_;
      ++spikes_in_row_;
      last_spike_us_ = s.stamp_us;
      return;
    }
  }
  spikes_in_row_ = 0;
  roll_ = s.roll_rad;
  pitch_ = s.pitch_rad;
  yaw_ = s.yaw_rad;
  roll_rate_ = s.roll_rate_rps;
  pitch_rate_ = s.pitch_rate_rps;
  yaw_rate_ = s.yaw_rate_rps;
  last_attitude_us_ = s.stamp_us;
  have_attitude_ = true;
}

void DeadReckoning::OnDepth(const hal::DepthSample& s) noexcept {
  repeats_ = have_depth_ && s.depth_m == z_ ? repeats_ + 1 : 0;
  if (faults_.frozen_depth_readings > 0 && repeats_ >= faults_.frozen_depth_readings) {
    frozen_s_ += static_cast<double>(s.stamp_us - last_depth_us_) * 1e-6;
    ++frozen_readings_;
  }
  z_ = s.depth_m;
  last_depth_us_ = s.stamp_us;
  have_depth_ = true;
}

double DeadReckoning::OpenHoldSeconds(std::int64_t stamp_us) const noexcept {
  const double gap = static_cast<double>(stamp_us - last_dvl_us_) * 1e-6;
  const double period = static_cast<double>(faults_.dvl_period_us) * 1e-6;
  if (!have_dvl_ || gap <= 0) return 0;
  if (!last_locked_) return gap;
  return period > 0 && gap > 1.5 * period ? gap - period : 0;
}

bool DeadReckoning::HoldingAt(std::int64_t stamp_us) const noexcept {
  return have_dvl_ && (!last_locked_ || OpenHoldSeconds(stamp_us) > 0);
}

double DeadReckoning::HoldSecondsAt(std::int64_t stamp_us) const noexcept {
  return hold_s_ + OpenHoldSeconds(stamp_us);
}

void DeadReckoning::OnDvl(const hal::DvlSample& s) noexcept {
  if (s.bottom_lock) {
    last_vx_ = s.vx_mps;
    last_vy_ = s.vy_mps;
    last_vz_ = s.vz_mps;
  } else {
    ++lost_lock_;
  }
  const geometry::Mat3 R = geometry::FromEulerZYX(roll_, pitch_, yaw_);
  const geometry::Vec3 vw = R * geometry::Vec3(last_vx_, last_vy_, last_vz_);
  if (have_dvl_) {
    const double dt = static_cast<double>(s.stamp_us - last_dvl_us_) * 1e-6;
    x_ += 0.5 * (vwx_ + vw.x()) * dt;
    y_ += 0.5 * (vwy_ + vw.y()) * dt;
    const double period = static_cast<double>(faults_.dvl_period_us) * 1e-6;
    if (!last_locked_ || !s.bottom_lock) {
      // (held whatever the period: the velocity of one end was not measured)
      hold_s_ += dt;  // one end of the interval had its velocity held
    } else if (period > 0 && dt > 1.5 * period) {
      hold_s_ += dt - period;  // a gap in the samples
    }
  }
  vwx_ = vw.x();
  vwy_ = vw.y();
  last_dvl_us_ = s.stamp_us;
  last_locked_ = s.bottom_lock;
  have_dvl_ = true;
}

void DeadReckoning::OnSample(const hal::SensorSample& s) noexcept {
  if (const auto* a = std::get_if<hal::AttitudeSample>(&s))
    OnAttitude(*a);
  else if (const auto* d = std::get_if<hal::DepthSample>(&s))
    OnDepth(*d);
  else if (const auto* v = std::get_if<hal::DvlSample>(&s))
    OnDvl(*v);
}

hal::PoseXyzRpy DeadReckoning::PoseAt(std::int64_t stamp_us) const noexcept {
  const double dt = have_dvl_ ? static_cast<double>(stamp_us - last_dvl_us_) * 1e-6 : 0.0;
  return {x_ + vwx_ * dt, y_ + vwy_ * dt, z_, roll_, pitch_, yaw_};
}

geometry::Pose3 DeadReckoning::Pose3At(std::int64_t stamp_us) const noexcept {
  const hal::PoseXyzRpy p = PoseAt(stamp_us);
  return {geometry::FromEulerZYX(p.roll_rad, p.pitch_rad, p.yaw_rad),
          geometry::Vec3(p.x_m, p.y_m, p.z_m)};
}

}  // namespace glossy::nav
