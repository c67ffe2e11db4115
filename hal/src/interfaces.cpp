// SPDX-License-Identifier: MIT
#include "hal/interfaces.hpp"

#include <time.h>

#include <cmath>
#include <numbers>

namespace glossy::hal {
namespace {

bool Finite(double v) noexcept { return std::isfinite(v); }

template <class... T>
bool AllFinite(T... v) noexcept {
  return (Finite(static_cast<double>(v)) && ...);
}

bool AngleOk(double a) noexcept { return std::fabs(a) <= 2.0 * std::numbers::pi; }

// Roll and yaw within ±2π, pitch within ±π/2 (Euler ZYX), as attitude samples.
bool AttitudeOk(double roll, double pitch, double yaw) noexcept {
  return AngleOk(roll) && std::fabs(pitch) <= std::numbers::pi / 2 && AngleOk(yaw);
}

bool FinitePose(const PoseXyzRpy& p) noexcept {
  return AllFinite(p.x_m, p.y_m, p.z_m, p.roll_rad, p.pitch_rad, p.yaw_rad);
}

bool WorldOk(double v) noexcept { return std::fabs(v) <= kMaxWorldCoordinateM; }

// A world pose: finite (checked first), position within the world bound, attitude as above.
bool WorldPoseOk(const PoseXyzRpy& p) noexcept {
  return WorldOk(p.x_m) && WorldOk(p.y_m) && WorldOk(p.z_m) &&
         AttitudeOk(p.roll_rad, p.pitch_rad, p.yaw_rad);
}

bool Check(const DvlSample& s, const ValidationOptions& o, RejectReason& r) noexcept {
  if (!AllFinite(s.vx_mps, s.vy_mps, s.vz_mps, s.altitude_m)) {
    r = RejectReason::kNonFinite;
    return false;
  }
  if (std::fabs(s.vx_mps) > o.max_speed_mps || std::fabs(s.vy_mps) > o.max_speed_mps ||
      std::fabs(s.vz_mps) > o.max_speed_mps || s.altitude_m < 0) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  return true;
}

bool Check(const AttitudeSample& s, const ValidationOptions&, RejectReason& r) noexcept {
  if (!AllFinite(s.roll_rad, s.pitch_rad, s.yaw_rad, s.roll_rate_rps, s.pitch_rate_rps,
                 s.yaw_rate_rps)) {
    r = RejectReason::kNonFinite;
    return false;
  }
  if (!AttitudeOk(s.roll_rad, s.pitch_rad, s.yaw_rad) || std::fabs(s.roll_rate_rps) > 20 ||
      std::fabs(s.pitch_rate_rps) > 20 || std::fabs(s.yaw_rate_rps) > 20) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  return true;
}

bool Check(const DepthSample& s, const ValidationOptions& o, RejectReason& r) noexcept {
  if (!Finite(s.pressure_pa)) {
    r = RejectReason::kNonFinite;
    return false;
  }
  const double depth = DepthFromPressure(s.pressure_pa, o);
  if (s.pressure_pa < 0 || depth < -1.0 || depth > o.max_depth_m) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  return true;
}

bool Fan(const SonarFan& f, const ValidationOptions& o, RejectReason& r) noexcept {
  if (f.beam_count == 0 || f.beam_count > kMaxBeams || f.beam_count != o.beams_per_scan) {
    r = RejectReason::kBadBeamCount;
    return false;
  }
  if (!AllFinite(f.fov_rad, f.beam_width_rad, f.min_range_m, f.max_range_m) ||
      !FinitePose(f.mount)) {
    r = RejectReason::kNonFinite;
    return false;
  }
  const PoseXyzRpy& m = f.mount;
  if (!(f.fov_rad > 0 && f.fov_rad < std::numbers::pi) ||
      !(f.beam_width_rad > 0 && f.beam_width_rad <= kMaxBeamWidthRad) ||
      !(f.min_range_m >= 0 && f.min_range_m < f.max_range_m && f.max_range_m <= kMaxSonarRangeM) ||
      std::fabs(m.x_m) > kMaxMountOffsetM || std::fabs(m.y_m) > kMaxMountOffsetM ||
      std::fabs(m.z_m) > kMaxMountOffsetM || !AngleOk(m.roll_rad) || !AngleOk(m.pitch_rad) ||
      !AngleOk(m.yaw_rad)) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  return true;
}

bool Check(const SonarScan& s, const ValidationOptions& o, RejectReason& r) noexcept {
  const SonarFan& f = s.fan;
  if (!Fan(f, o, r)) return false;
  for (std::size_t i = 0; i < f.beam_count; ++i) {
    if (!Finite(static_cast<double>(s.range_m[i])) ||
        !Finite(static_cast<double>(s.intensity[i]))) {
      r = RejectReason::kNonFinite;
      return false;
    }
  }
  // Ranges are compared in float: the fan limits are doubles, the ranges floats.
  const auto lo = static_cast<float>(f.min_range_m);
  const auto hi = static_cast<float>(f.max_range_m);
  for (std::size_t i = 0; i < f.beam_count; ++i) {
    const float range = s.range_m[i];
    if (range == SonarScan::kNoReturn) continue;
    if (range < lo || range > hi || s.intensity[i] < 0) {
      r = RejectReason::kOutOfRange;
      return false;
    }
  }
  return true;
}

bool Check(const VehicleStatus& s, const ValidationOptions&, RejectReason& r) noexcept {
  if (s.collisions < (s.collision ? 1U : 0U)) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  return true;
}

bool FiniteWaypoint(const Waypoint& w) noexcept {
  return AllFinite(w.x_m, w.y_m, w.z_m, w.yaw_rad, w.speed_mps);
}

}  // namespace

const char* StreamName(Stream s) noexcept {
  switch (s) {
    case Stream::kDvl:
      return "dvl";
    case Stream::kAttitude:
      return "attitude";
    case Stream::kDepth:
      return "depth";
    case Stream::kSonar:
      return "sonar";
    case Stream::kStatus:
      return "status";
  }
  return "?";
}

std::int64_t StampOf(const SensorSample& s) noexcept {
  return std::visit([](const auto& v) { return v.stamp_us; }, s);
}

const char* RejectReasonName(RejectReason r) noexcept {
  switch (r) {
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kOutOfRange:
      return "out_of_range";
    case RejectReason::kTimeBackwards:
      return "time_backwards";
    case RejectReason::kBadBeamCount:
      return "bad_beam_count";
    case RejectReason::kTimeJump:
      return "time_jump";
  }
  return "?";
}

std::uint64_t StreamStats::TotalRejected() const noexcept {
  std::uint64_t n = 0;
  for (std::uint64_t v : rejected) n += v;
  return n;
}

double DepthFromPressure(double pressure_pa, const ValidationOptions& o) noexcept {
  return (pressure_pa - o.atmospheric_pressure_pa) / (o.water_density_kgm3 * o.gravity_mps2);
}

double PressureAtDepth(double depth_m, const ValidationOptions& o) noexcept {
  return o.atmospheric_pressure_pa + depth_m * o.water_density_kgm3 * o.gravity_mps2;
}

bool CheckSample(const SensorSample& sample, const ValidationOptions& options,
                 RejectReason& reason) noexcept {
  return std::visit([&](const auto& s) { return Check(s, options, reason); }, sample);
}

bool CheckFan(const SonarFan& fan, const ValidationOptions& options,
              RejectReason& reason) noexcept {
  return Fan(fan, options, reason);
}

bool CheckTruePose(const TruePose& p, const ValidationOptions& o, RejectReason& r) noexcept {
  if (!FinitePose(p.pose) || !AllFinite(p.u_mps, p.v_mps, p.w_mps)) {
    r = RejectReason::kNonFinite;
    return false;
  }
  if (!WorldPoseOk(p.pose) || std::fabs(p.u_mps) > o.max_speed_mps ||
      std::fabs(p.v_mps) > o.max_speed_mps || std::fabs(p.w_mps) > o.max_speed_mps) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  return true;
}

bool CheckTrueScan(const TrueScan& s, const ValidationOptions&, RejectReason& r) noexcept {
  if (s.beam_count > kMaxBeams) {
    r = RejectReason::kBadBeamCount;
    return false;
  }
  if (!FinitePose(s.vehicle)) {
    r = RejectReason::kNonFinite;
    return false;
  }
  for (std::size_t i = 0; i < s.beam_count; ++i) {
    if (!AllFinite(s.point_m[3 * i], s.point_m[3 * i + 1], s.point_m[3 * i + 2])) {
      r = RejectReason::kNonFinite;
      return false;
    }
  }
  if (!WorldPoseOk(s.vehicle)) {
    r = RejectReason::kOutOfRange;
    return false;
  }
  for (std::size_t i = 0; i < s.beam_count; ++i) {
    if (s.hit[i] > 1 || (s.hit[i] == 1 && !(WorldOk(static_cast<double>(s.point_m[3 * i])) &&
                                            WorldOk(static_cast<double>(s.point_m[3 * i + 1])) &&
                                            WorldOk(static_cast<double>(s.point_m[3 * i + 2]))))) {
      r = RejectReason::kOutOfRange;
      return false;
    }
  }
  return true;
}

bool SensorSource::Accept(SensorSample& sample) noexcept {
  const auto k = static_cast<std::size_t>(StreamOf(sample));
  StreamStats& st = stats_[k];
  ++st.received;
  // Sequence bookkeeping covers every sample the source produced, valid or not: a rejected
  // sample was received, so it is not missing.
  std::uint32_t seq = 0;
  std::visit([&](const auto& v) { seq = v.seq; }, sample);
  if (seq_seen_[k]) {
    if (seq < last_seq_[k]) {
      ++st.restarts;
    } else if (seq > last_seq_[k] + 1) {
      st.missed += seq - last_seq_[k] - 1;
      ++st.gaps;
    }
  }
  seq_seen_[k] = true;
  last_seq_[k] = seq;

  RejectReason reason{};
  if (!CheckSample(sample, options_, reason)) {
    ++st.rejected[static_cast<std::size_t>(reason)];
    return false;
  }
  const std::int64_t stamp = StampOf(sample);
  if (seen_[k]) {
    if (stamp <= st.last_stamp_us) {
      ++st.rejected[static_cast<std::size_t>(RejectReason::kTimeBackwards)];
      return false;
    }
    std::int64_t step = 0;
    if (__builtin_sub_overflow(stamp, st.last_stamp_us, &step)) step = INT64_MAX;
    if (step > options_.max_time_jump_us) {
      // A jump this large is believed only when the following samples confirm it (a long
      // outage of the source); a single wild stamp would otherwise jam the stream.
      const bool follows = jump_count_[k] > 0 && stamp > jump_stamp_[k] &&
                           stamp - jump_stamp_[k] <= options_.max_time_jump_us;
      jump_count_[k] = follows ? jump_count_[k] + 1 : 1;
      jump_stamp_[k] = stamp;
      if (jump_count_[k] < kJumpConfirmations) {
        ++st.rejected[static_cast<std::size_t>(RejectReason::kTimeJump)];
        return false;
      }
    }
    if (step > st.largest_gap_us) st.largest_gap_us = step;
  }
  jump_count_[k] = 0;
  seen_[k] = true;
  st.last_stamp_us = stamp;
  if (auto* d = std::get_if<DepthSample>(&sample)) {
    d->depth_m = DepthFromPressure(d->pressure_pa, options_);
  }
  ++st.delivered;
  return true;
}

NextResult SensorSource::Next(SensorSample& out, std::int64_t timeout_us) noexcept {
  SteadyClock clock;
  // Waits are bounded to an hour per call, so "forever" (INT64_MAX) cannot overflow.
  const std::int64_t wait =
      timeout_us <= 0 ? 0 : (timeout_us > kMaxWaitUs ? kMaxWaitUs : timeout_us);
  const std::int64_t deadline = clock.NowUs() + wait;
  for (;;) {
    const std::int64_t remaining = deadline - clock.NowUs();
    NextResult r = DoNext(out, remaining > 0 ? remaining : 0);
    if (r.outcome != NextOutcome::kSample) return r;
    if (observer_ != nullptr) observer_->OnSample(out);
    if (Accept(out)) return r;
    if (clock.NowUs() >= deadline && timeout_us > 0) return {NextOutcome::kTimeout, {}};
  }
}

Status CheckTrajectory(const Trajectory& command) noexcept {
  if (command.count == 0 || command.count > kMaxWaypoints) {
    return Status::Error(ErrorCode::kInvalidArgument, "trajectory %u: %u waypoints (1..%d allowed)",
                         command.id, command.count, kMaxWaypoints);
  }
  for (int i = 0; i < command.count; ++i) {
    const Waypoint& w = command.waypoints[static_cast<std::size_t>(i)];
    if (!FiniteWaypoint(w) || w.speed_mps < 0) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "trajectory %u: waypoint %d is not finite or has a negative speed",
                           command.id, i);
    }
  }
  return Status::Ok();
}

Status CommandSink::Send(const Trajectory& command) noexcept {
  if (Status s = CheckTrajectory(command); !s.ok()) {
    ++stats_.rejected;
    return s;
  }
  if (observer_ != nullptr) observer_->OnCommand(command);
  Status s = DoSend(command);
  if (s.ok()) {
    ++stats_.sent;
  } else {
    ++stats_.failed;
  }
  return s;
}

std::int64_t SteadyClock::DoNowUs() const noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

}  // namespace glossy::hal
