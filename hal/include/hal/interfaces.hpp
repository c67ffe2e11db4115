// SPDX-License-Identifier: MIT
// The HAL's interfaces in the non-virtual-interface style: public methods validate, convert and
// count; backends implement the private Do… hooks. Nothing invalid reaches the algorithms.
#pragma once

#include <array>
#include <cstdint>

#include "alloc/status.hpp"
#include "hal/messages.hpp"
#include "hal/truth.hpp"

namespace glossy::hal {

/// Why a sample was refused at the HAL boundary.
enum class RejectReason : std::uint8_t {
  kNonFinite = 0,  ///< NaN or infinity in any field.
  kOutOfRange,     ///< Negative or out-of-window range, implausible value, bad fan geometry.
  kTimeBackwards,  ///< Stamp not after the previous accepted stamp of the same stream.
  kBadBeamCount,   ///< Beam count 0, above kMaxBeams, or not the configured count.
  kTimeJump,       ///< Stamp more than max_time_jump_us ahead, not (yet) confirmed.
};
inline constexpr int kRejectReasonCount = 5;
/// Consecutive samples that must agree before a forward time jump is believed.
inline constexpr int kJumpConfirmations = 3;
/// Longest single wait of SensorSource::Next (longer timeouts are cut to it).
inline constexpr std::int64_t kMaxWaitUs = 3600LL * 1000000;

/// Physical bounds of the field checks (docs/hal.md, "Validation"). A profiling sonar's window
/// ends within 500 m (hal.sonar.max_range_m's limit; the longest-range profilers reach about
/// 200 m, and a 500 m ray crosses at most √3 · 500 / 0.01 ≈ 86,600 voxels, inside OctoMap's
/// 100,000-key ray at the finest map resolution).
inline constexpr double kMaxSonarRangeM = 500.0;
/// Widest sonar beam (across the fan), rad: 90°.
inline constexpr double kMaxBeamWidthRad = 1.5707963267948966;
/// Largest offset of the sonar from the vehicle's body origin, m, per axis (as
/// hal.sonar.mount_position_m); the mount's angles lie within ±2π.
inline constexpr double kMaxMountOffsetM = 10.0;
/// Largest |coordinate| of a true position or true return, m (the simulator's worlds are
/// bounded by 10^6 m).
inline constexpr double kMaxWorldCoordinateM = 1.0e6;

/// Lower-case name of a reason ("time_backwards").
const char* RejectReasonName(RejectReason r) noexcept;

/// Counters of one stream.
struct StreamStats {
  std::uint64_t received = 0;                                ///< Samples the backend produced.
  std::uint64_t delivered = 0;                               ///< Samples that passed validation.
  std::array<std::uint64_t, kRejectReasonCount> rejected{};  ///< Refused, per reason.
  std::uint64_t missed = 0;    ///< Samples missing according to the source's sequence numbers.
  std::uint64_t gaps = 0;      ///< Times the sequence jumped forward (missed > 0 in one step).
  std::uint64_t restarts = 0;  ///< Times the sequence went back (the source restarted).
  std::int64_t last_stamp_us = 0;
  std::int64_t largest_gap_us = 0;  ///< Largest stamp step between delivered samples.

  [[nodiscard]] std::uint64_t TotalRejected() const noexcept;
};

/// What the HAL checks and derives, from the configuration.
struct ValidationOptions {
  std::uint16_t beams_per_scan = 96;   ///< Scans must carry exactly this many beams.
  double water_density_kgm3 = 1000.0;  ///< ρ of depth = (p − p_atm) / (ρ g).
  double atmospheric_pressure_pa = 101325.0;
  double gravity_mps2 = 9.80665;
  double max_speed_mps = 10.0;               ///< DVL velocities beyond this are implausible.
  double max_depth_m = 6000.0;               ///< Depths outside [−1, max] are implausible.
  std::int64_t max_time_jump_us = 60000000;  ///< Larger forward steps need confirmation.
};

/// Sees every raw sample and command crossing the HAL (the recorder), before validation.
class HalObserver {
 public:
  virtual ~HalObserver() = default;
  /// A sample as the backend produced it.
  virtual void OnSample(const SensorSample& sample) = 0;
  /// A command as the caller sent it.
  virtual void OnCommand(const Trajectory& command) = 0;
};

/// How a call to SensorSource::Next ended.
enum class NextOutcome : std::uint8_t { kSample, kTimeout, kEndOfStream, kError };

/// Outcome of Next; `status` carries the message when outcome is kError.
struct NextResult {
  NextOutcome outcome = NextOutcome::kSample;
  Status status;
};

/// A source of sensor samples (simulator, log, vehicle link).
class SensorSource {
 public:
  explicit SensorSource(const ValidationOptions& options) noexcept : options_(options) {}
  virtual ~SensorSource() = default;
  SensorSource(const SensorSource&) = delete;
  SensorSource& operator=(const SensorSource&) = delete;

  /// Waits up to `timeout_us` for the next valid sample and stores it in `out`. Invalid samples
  /// are counted and skipped; depth samples get depth_m from their pressure.
  NextResult Next(SensorSample& out, std::int64_t timeout_us) noexcept;

  /// Counters of one stream.
  [[nodiscard]] const StreamStats& Stats(Stream s) const noexcept {
    return stats_[static_cast<std::size_t>(s)];
  }
  /// Attaches (or with nullptr detaches) the observer of raw samples.
  void SetObserver(HalObserver* observer) noexcept { observer_ = observer; }
  /// The validation options in force.
  [[nodiscard]] const ValidationOptions& Options() const noexcept { return options_; }

 private:
  /// Produces the next raw sample, waiting at most `timeout_us`.
  virtual NextResult DoNext(SensorSample& out, std::int64_t timeout_us) noexcept = 0;

  bool Accept(SensorSample& sample) noexcept;

  ValidationOptions options_;
  std::array<StreamStats, kStreamCount> stats_{};
  std::array<bool, kStreamCount> seen_{};      // a sample of the stream was delivered
  std::array<bool, kStreamCount> seq_seen_{};  // a sample of the stream was received
  std::array<std::uint32_t, kStreamCount> last_seq_{};
  std::array<int, kStreamCount> jump_count_{};
  std::array<std::int64_t, kStreamCount> jump_stamp_{};
  HalObserver* observer_ = nullptr;
};

/// Counters of a command sink.
struct CommandStats {
  std::uint64_t sent = 0;
  std::uint64_t rejected = 0;  ///< Refused by validation (never reached the vehicle).
  std::uint64_t failed = 0;    ///< Valid, but the backend could not send.
};

/// Where trajectory commands go.
class CommandSink {
 public:
  virtual ~CommandSink() = default;
  CommandSink() = default;
  CommandSink(const CommandSink&) = delete;
  CommandSink& operator=(const CommandSink&) = delete;

  /// Validates (1..kMaxWaypoints finite waypoints, non-negative speeds) and sends `command`.
  Status Send(const Trajectory& command) noexcept;
  /// Counters.
  [[nodiscard]] const CommandStats& Stats() const noexcept { return stats_; }
  /// Attaches (or with nullptr detaches) the observer of commands.
  void SetObserver(HalObserver* observer) noexcept { observer_ = observer; }

 private:
  /// Sends a validated command.
  virtual Status DoSend(const Trajectory& command) noexcept = 0;

  CommandStats stats_;
  HalObserver* observer_ = nullptr;
};

/// A monotonic clock in microseconds.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Now, in microseconds since an arbitrary fixed origin.
  [[nodiscard]] std::int64_t NowUs() const noexcept { return DoNowUs(); }

 private:
  [[nodiscard]] virtual std::int64_t DoNowUs() const noexcept = 0;
};

/// CLOCK_MONOTONIC: shared by all processes of the machine, so stamps of a restarted vehicle
/// process continue forward.
class SteadyClock final : public Clock {
 private:
  [[nodiscard]] std::int64_t DoNowUs() const noexcept override;
};

/// True when every field of `sample` is valid; otherwise false with the first failing check in
/// `reason`. Checks fields only (not time order).
[[nodiscard]] bool CheckSample(const SensorSample& sample, const ValidationOptions& options,
                               RejectReason& reason) noexcept;
/// Checks a sonar fan's fields (beam count against options, geometry, mount) as CheckSample does.
[[nodiscard]] bool CheckFan(const SonarFan& fan, const ValidationOptions& options,
                            RejectReason& reason) noexcept;
/// Checks ground truth the same way: finite, position within kMaxWorldCoordinateM, angles as
/// attitude samples, velocities within options.max_speed_mps.
[[nodiscard]] bool CheckTruePose(const TruePose& pose, const ValidationOptions& options,
                                 RejectReason& reason) noexcept;
/// Checks a true scan: beam count within kMaxBeams, its vehicle pose as CheckTruePose, hit flags
/// 0 or 1, every point finite and every hit within kMaxWorldCoordinateM.
[[nodiscard]] bool CheckTrueScan(const TrueScan& scan, const ValidationOptions& options,
                                 RejectReason& reason) noexcept;

/// Checks a trajectory command as CommandSink::Send does (1..kMaxWaypoints waypoints, finite,
/// non-negative speeds); the message names the trajectory and the waypoint.
[[nodiscard]] Status CheckTrajectory(const Trajectory& command) noexcept;

/// The depth in metres of an absolute pressure.
[[nodiscard]] double DepthFromPressure(double pressure_pa, const ValidationOptions& o) noexcept;
/// The absolute pressure at a depth (the inverse of DepthFromPressure).
[[nodiscard]] double PressureAtDepth(double depth_m, const ValidationOptions& o) noexcept;

}  // namespace glossy::hal
