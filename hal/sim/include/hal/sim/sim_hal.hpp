// SPDX-License-Identifier: MIT
// SimHal: the in-process, deterministic simulator of the HAUV in a world (ARCHITECTURE.md §4.3).
// Time advances only when samples are asked for (lockstep): the sample sequence is a function
// of (world, options, seed) alone.
#pragma once

#include <array>
#include <cstdint>
#include <random>

#include "alloc/ring.hpp"
#include "config/config.hpp"
#include "hal/interfaces.hpp"
#include "hal/sim/world.hpp"
#include "hal/truth.hpp"

namespace glossy::hal::sim {

/// Sensor noise of the simulator. Calibrate() derives it from the pose-graph noise so that the
/// per-submap XYH odometry error has covariance Ψ and the ZPR error Φ (Table III).
struct NoiseModel {
  double dvl_white_sigma_mps = 0;  ///< Per DVL sample, each body axis.
  double dvl_bias_sigma_mps = 0;   ///< Stationary σ of the Gauss–Markov DVL bias, each axis.
  double dvl_bias_tau_s = 300;     ///< Bias correlation time.
  double yaw_white_sigma_rad = 0;  ///< Per AHRS sample.
  double yaw_walk_rad2_per_s = 0;  ///< Heading random walk (gyro drift) variance rate.
  /// Per-submap drift (config::SimDrift::kPerSubmap): submaps are runs of `steps_every_scans`
  /// sonar scans from the first one dead reckoning can place. For each submap after the first,
  /// one DVL sample's body x and y velocity is off by one draw of σ = `dvl_step_sigma_mps`: the
  /// first locked DVL sample after the previous submap's last scan (dead reckoning extrapolates
  /// it at once, so the submap's first one or two scans carry part of the step; docs/hal.md).
  /// The AHRS heading error steps by one draw of `yaw_step_sigma_rad` at the first attitude
  /// sample after the previous submap's last scan. No drift in between. steps_every_scans 0:
  /// continuous drift only.
  std::uint32_t steps_every_scans = 0;
  double dvl_step_sigma_mps = 0;
  double yaw_step_sigma_rad = 0;
  double roll_sigma_rad = 0, pitch_sigma_rad = 0;
  double depth_sigma_m = 0;      ///< Depth equivalent of the pressure noise.
  double rate_sigma_rps = 1e-4;  ///< Body-rate noise.
  double range_sigma_m = 0;      ///< σ_r of sonar ranges.
  double dropout_probability = 0;
};

/// Noise such that over one submap (`submap_duration_s`, `scans_per_submap` scans) dead
/// reckoning from DVL at `dvl_rate_hz` and AHRS drifts by Ψ = diag(xyh_variance) and ZPR
/// samples scatter by Φ. Continuous drift:
///   Ψ_xy = σ_w² T / f_dvl + σ_b² T²   (split by `bias_fraction`),
///   Ψ_h  = q T + 2 σ_ψ²                (white share `yaw_white_fraction`).
/// Per-submap drift: Ψ_xy = σ_v² / f_dvl² (one DVL sample off by σ_v), Ψ_h = σ_s² + 2 σ_ψ².
[[nodiscard]] NoiseModel Calibrate(const config::Vec3& xyh_variance,
                                   const config::Vec3& zpr_variance, double submap_duration_s,
                                   double dvl_rate_hz, double bias_fraction,
                                   double yaw_white_fraction, config::SimDrift drift,
                                   std::uint32_t scans_per_submap);

/// Everything SimHal needs, usually from the configuration.
struct SimOptions {
  hal::ValidationOptions validation;
  hal::SonarFan fan;
  std::int64_t physics_step_us = 10000;
  std::int64_t dvl_period_us = 200000, attitude_period_us = 50000, depth_period_us = 100000,
               sonar_period_us = 100000, status_period_us = 500000;
  Vec3 max_velocity_mps{0.5, 0.3, 0.3};
  Vec3 max_accel_mps2{0.2, 0.2, 0.2};
  double max_yaw_rate_rps = 0.26, max_yaw_accel_rps2 = 0.26;
  double default_speed_mps = 0.25;
  double collision_radius_m = 0.4;
  NoiseModel noise;
  std::uint64_t seed = 1;
  std::int64_t start_stamp_us = 1000000;  ///< Stamp of simulated time 0.
  std::int64_t duration_us = 0;           ///< End of stream after this much time (0: never).
  config::SimFaults faults;               ///< Injected sensor faults (hal.sim.faults).
};

/// SimOptions from a configuration (rates rounded to whole physics steps).
[[nodiscard]] SimOptions SimOptionsFromConfig(const config::Config& c);

/// Under the `malformed` fault every kMalformEvery-th sample of each stream (by its sequence
/// number) is malformed.
inline constexpr std::uint32_t kMalformEvery = 5;
/// True when `sample` is one the `malformed` fault spoils.
[[nodiscard]] bool MalformDue(const hal::SensorSample& sample) noexcept;
/// Spoils `sample` the way the n-th malformed sample of its stream is spoiled (the ways cycle:
/// DVL a NaN or a 1 km/s velocity; attitude a NaN roll or a 100 rad/s yaw rate; depth a NaN or
/// a negative pressure; sonar half the beams, a 1,000 km range or a NaN intensity; vehicle
/// status a collision counted 0 times) and returns the reason the HAL boundary must refuse it
/// for. glossy sim --dds publishes such samples after its own boundary, to try glossyd's.
hal::RejectReason Malform(hal::SensorSample& sample, std::uint64_t n) noexcept;

/// The simulated vehicle: state and a hovering kinematic model with a waypoint follower.
struct VehicleState {
  Vec3 position = Vec3::Zero();
  double yaw_rad = 0, roll_rad = 0, pitch_rad = 0;
  Vec3 velocity = Vec3::Zero();  ///< Surge, sway, heave in the heading frame.
  double yaw_rate_rps = 0;
};

/// The in-process simulator backend.
class SimHal final : public hal::SensorSource, public hal::CommandSink {
 public:
  /// `world` must outlive the SimHal.
  SimHal(const World& world, const SimOptions& options);

  /// Gives ground truth to `sink` (evaluation code, the recorder); nullptr stops it.
  void SetTruthSink(hal::TruthSink* sink) noexcept { truth_ = sink; }
  /// Simulated time since start.
  [[nodiscard]] std::int64_t SimTimeUs() const noexcept { return time_us_; }
  /// The vehicle's status now.
  [[nodiscard]] const hal::VehicleStatus& CurrentStatus() const noexcept { return status_; }
  /// Rays cast so far (for the benchmark).
  [[nodiscard]] std::uint64_t RaysCast() const noexcept { return rays_; }
  /// Returns the sonar dropped at random (noise.dropout_probability): reported as no return.
  [[nodiscard]] std::uint64_t Dropouts() const noexcept { return dropouts_; }
  /// The samples due but not yet delivered (items: capacity, depth, high-water, dropped).
  [[nodiscard]] alloc::ResourceStats PendingStats() const noexcept { return pending_.Stats(); }
  /// Advances the simulation by one physics step and queues the samples that fall due.
  void Step() noexcept;
  /// Casts one sonar scan at the vehicle's true pose now (benchmarks call it directly).
  void CastScan(hal::SonarScan& scan, hal::TrueScan& truth) noexcept;

 private:
  hal::NextResult DoNext(hal::SensorSample& out, std::int64_t timeout_us) noexcept override;
  Status DoSend(const hal::Trajectory& command) noexcept override;

  double Gauss() noexcept;
  double Uniform() noexcept;
  void Move(double dt) noexcept;
  void Emit(const hal::SensorSample& s) noexcept;
  [[nodiscard]] std::int64_t Stamp() const noexcept { return options_.start_stamp_us + time_us_; }
  // The fault of `kind` under way now (simulated time), or nullptr.
  [[nodiscard]] const config::SimFault* Active(config::SimFaultKind kind) const noexcept;
  // How far time_jump faults have moved the stamps by now.
  [[nodiscard]] std::int64_t JumpUs() const noexcept;
  // A sample's stamp under out_of_order: every other one before the stream's previous stamp.
  [[nodiscard]] std::int64_t Ordered(std::int64_t stamp, std::int64_t period_us,
                                     std::uint32_t seq) const noexcept;
  // Emit, twice under duplicate.
  void Send(const hal::SensorSample& s) noexcept;
  [[nodiscard]] hal::PoseXyzRpy TruePoseNow() const noexcept;

  const World& world_;
  SimOptions options_;
  std::mt19937_64 rng_;
  VehicleState state_;
  Vec3 dvl_bias_ = Vec3::Zero();
  double yaw_drift_rad_ = 0;
  // Per-submap drift: scans since dead reckoning could use them, and the steps not yet taken.
  std::uint32_t scans_since_ready_ = 0;
  std::array<bool, hal::kStreamCount> sent_{};
  bool dvl_step_due_ = false;
  bool dvl_previous_locked_ = false;  // the last DVL period sent a sample with bottom lock
  bool yaw_step_due_ = false;
  std::int64_t time_us_ = 0;
  std::array<std::uint32_t, hal::kStreamCount> seq_{};
  hal::Trajectory trajectory_{};
  bool have_trajectory_ = false;
  hal::VehicleStatus status_{};
  bool in_contact_ = false;
  std::int64_t blocked_us_ = 0;
  Vec3 contact_point_ = Vec3::Zero();
  bool holding_ = false;
  Vec3 hold_position_ = Vec3::Zero();
  double hold_yaw_ = 0;
  static constexpr std::int64_t kGiveUpBlockedUs = 2000000;
  std::uint64_t rays_ = 0;
  std::uint64_t dropouts_ = 0;
  std::array<std::uint64_t, hal::kStreamCount> malformed_{};
  hal::TruthSink* truth_ = nullptr;
  double last_pressure_pa_ = 0;  // the reading a frozen depth sensor repeats
  bool have_pressure_ = false;
  // Samples due but not yet delivered (at most one per stream per step, twice that duplicated).
  static constexpr std::size_t kPending = 2 * 8;
  alloc::InlineRing<hal::SensorSample, kPending> pending_;
};

}  // namespace glossy::hal::sim
