// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace glossy::config {

/// Three doubles: a position, a size or a diagonal, units in the field's name.
using Vec3 = std::array<double, 3>;

/// memory: the budget MemoryPlan must fit.
struct MemoryConfig {
  std::uint64_t budget_bytes = 0;  ///< The plan may not exceed this.
  bool prefault = true;            ///< Touch every page of the plan at start.
};

/// capacities: the sizes every fixed container is built with.
struct CapacityConfig {
  std::uint64_t max_submaps = 0;
  std::uint64_t scans_per_submap = 0;  ///< Table III "submap size" (100 scans).
  std::uint64_t beams_per_scan = 0;    ///< Profiling sonar beams (96).
  std::uint64_t max_factors = 0;       ///< Pose-graph factors of all kinds.
  std::uint64_t max_factor_blocks =
      0;  ///< 6 × 6 blocks of the pose graph's Cholesky factor (fill).
  std::uint64_t max_loop_closures = 0;
  std::uint64_t max_keypoints_per_submap = 0;
  std::uint64_t rrt_max_nodes = 0;
};

/// queues: depth of each bounded queue between threads.
struct QueueConfig {
  std::uint64_t dvl_depth = 0;
  std::uint64_t attitude_depth = 0;
  std::uint64_t depth_depth = 0;
  std::uint64_t sonar_depth = 0;
  std::uint64_t status_depth = 0;
  std::uint64_t command_depth = 0;
  std::uint64_t submap_depth = 0;
};

/// map: Table III's OctoMap volume, initial free space and voxel resolution.
struct MapConfig {
  Vec3 volume_min_m{};  ///< World-frame corner of the 10 × 10 × 3.75 m volume.
  Vec3 volume_max_m{};
  Vec3 initial_free_space_m{};  ///< Box (3 × 3 × 4 m) around the start taken as free.
  double voxel_resolution_m = 0;
  std::uint64_t initial_free_space_submaps = 0;  ///< Trusted until so many submaps (0: always).
  double refusion_tolerance_m = 0;    ///< A submap re-fuses when its pose moved more than this,
  double refusion_tolerance_rad = 0;  ///< or turned more than this.
};

/// Which scan's pose is a submap's base (its pose-graph node).
enum class SubmapAnchor : std::uint8_t { kMiddle, kFirst };

/// slam: noise of the pose-graph factors (Table III) and where submaps are anchored.
struct SlamConfig {
  Vec3 odometry_xyh_variance{};             ///< Ψ diagonal: m², m², rad² per submap.
  Vec3 absolute_zpr_variance{};             ///< Φ diagonal: m², rad², rad².
  double prior_position_variance_m2 = 0;    ///< Σ_0 translation block.
  double prior_rotation_variance_rad2 = 0;  ///< Σ_0 rotation block.
  /// "middle" (default) or "first": the scan whose vehicle pose is a closed submap's base.
  SubmapAnchor submap_anchor = SubmapAnchor::kMiddle;
  /// σ of the vehicle's velocity while dead reckoning holds it (no DVL lock, no DVL samples, a
  /// frozen depth sensor): the odometry's Ψ (x, y) and the ZPR's Φ (z) grow by (σ · hold)².
  double degraded_velocity_sigma_mps = 0;
  /// An AHRS sample whose roll, pitch or yaw jumps further than this from the last one is a
  /// spike: dead reckoning ignores it (counted), unless five come in a row.
  double attitude_spike_deg = 0;
  /// After this many depth readings in a row that repeat the one before exactly, the depth
  /// sensor counts as frozen (0: never).
  std::uint64_t frozen_depth_readings = 0;
};

/// saliency: the bag of 3D words.
struct SaliencyConfig {
  std::uint64_t dictionary_size = 0;  ///< Table III (50 words).
};

/// planner: next-best-view RRT and revisit paths.
struct PlannerConfig {
  double rrt_extension_m = 0;        ///< Table III (1.5 m).
  double virtual_velocity_mps = 0;   ///< Table III (0.5 m/s), scales virtual odometry noise.
  Vec3 vehicle_box_m{};              ///< Collision box of the HAUV.
  std::uint64_t nbv_iterations = 0;  ///< RRT samples per next-best-view call.
  std::uint64_t nbv_max_iterations =
      0;                      ///< While no branch is worth nbv_min_gain, up to this many.
  double nbv_lambda = 0;      ///< Gain discount per metre of path (Bircher's λ).
  double nbv_min_gain = 0;    ///< Exploration is complete below this branch value.
  double min_depth_m = 0;     ///< The planner keeps the vehicle's centre at least this deep …
  double max_depth_m = 0;     ///< … and no deeper than this (also inside the world's water).
  double depth_margin_m = 0;  ///< Clearance kept from the surface and the floor.
  std::uint64_t gain_beam_stride = 0;  ///< Every n-th sonar beam is cast for gains.
};

/// Which of the paper's methods runs.
enum class PolicyMethod : std::uint8_t { kOurs, kNoRevisit, kRandomRevisit, kDeadReckoning };

/// policy: Algorithm 1.
struct PolicyConfig {
  PolicyMethod method = PolicyMethod::kOurs;
  std::uint64_t revisit_candidates = 0;  ///< Table III N (3).
  double allowed_d_opt = 0;  ///< D(Σ_allow) of Eq. 5 (docs/policy.md: how it was calibrated).
  double alpha = 0;          ///< Eq. 6 weighting α (0.6).
  std::uint64_t exclude_recent_submaps = 0;    ///< The newest submaps are never candidates.
  std::uint64_t revisit_cooldown_submaps = 0;  ///< A submap revisited or failed is skipped so long.
  double revisit_reached_m = 0;                ///< A revisit's sweep pose is reached this close …
  double revisit_reached_deg = 0;  ///< … and with its heading within this many degrees.
};

/// features: normals, Harris3D and SHOT of a submap's cloud (Section III-A).
struct FeaturesConfig {
  double normal_radius_m = 0;
  double harris_radius_m = 0;
  double harris_threshold = 0;
  double shot_radius_m = 0;
  std::string vocabulary_file;  ///< The bag of words (saliency.dictionary_size words).
};

/// loop_closure: candidates, ICP and validation (ARCHITECTURE.md §4.6, docs/loop-closures.md).
struct LoopClosureConfig {
  std::uint64_t max_candidates = 0;  ///< ICP attempts per closed submap at most.
  double min_predicted_overlap = 0;  ///< Fraction of the new submap's cells seen by a candidate.
  double mahalanobis_gate = 0;       ///< χ² (3 DoF) gate of the predicted relative pose.
  double icp_max_correspondence_m = 0;
  std::uint64_t icp_max_iterations = 0;
  std::uint64_t min_inliers = 0;
  double min_inlier_ratio = 0;
  double max_rmse_m = 0;
  double degeneracy_ratio = 0;  ///< λ_min / λ_max of the ICP Hessian below: degenerate.
  double consistency_gate = 0;  ///< χ² (3 DoF) gate of ICP's result against the prediction.
  Vec3 covariance_floor_xyh{};  ///< Γ is never tighter than this (m², m², rad²).
  /// Γ gains drift_scale × Ψ × (ū_c + ū_q), ū where in its submap (in submap durations from
  /// the base scan) a cloud's overlap was seen: dead reckoning drifts inside a submap and no
  /// rigid fit removes that distortion (docs/loop-closures.md §10). 0: no drift term (the
  /// default: the simulator's per-submap drift leaves none inside a submap but part of a step
  /// on its first one or two scans, §11 and docs/hal.md).
  double drift_scale = 0;
  double normal_radius_m = 0;  ///< Target normals for point-to-plane ICP and degeneracy.
  /// A match with one of x, y, heading unconstrained (a wall alone: the slide along it) is kept
  /// as a partial closure: ICP holds that motion and Γ carries no information along it.
  bool partial_closures = true;
};

/// mission: how glossyd flies (ends).
struct MissionConfig {
  std::uint64_t submaps = 0;  ///< A mission ends after this many submaps (the paper's 25).
  double max_duration_s = 0;  ///< … or after this much simulated time.
  /// … or, with a live backend (dds), when no sample came for this long.
  double silence_timeout_s = 0;
};

/// Where sensor samples come from.
enum class HalBackend : std::uint8_t { kSim, kReplay, kDds };

/// hal.sonar: the profiling sonar's fan and mount (the paper's 96 beams over 29° × 1°).
struct SonarConfig {
  double fov_deg = 0;         ///< Fan width; beams spread in the sonar x–z plane.
  double beam_width_deg = 0;  ///< Across the fan.
  double min_range_m = 0;
  double max_range_m = 0;
  Vec3 mount_position_m{};  ///< Sonar origin in the body frame (forward, right, down).
  Vec3 mount_rpy_deg{};     ///< Roll, pitch, yaw of the sonar frame; pitch < 0 looks down.
  double rate_hz = 0;       ///< Scans per second; a submap lasts scans_per_submap / this.
};

/// hal.sim.drift_model (docs/hal.md, "Noise calibration").
enum class SimDrift : std::uint8_t { kPerSubmap, kContinuous };

/// hal.sim: the simulator's step, vehicle limits and noise (calibrated against slam.*).
struct SimConfig {
  double physics_rate_hz = 0;  ///< Sensor rates (hal.*_rate_hz) are rounded to whole steps.
  Vec3 max_velocity_mps{};     ///< Surge, sway, heave.
  Vec3 max_accel_mps2{};
  double max_yaw_rate_dps = 0;
  double max_yaw_accel_dps2 = 0;
  double default_speed_mps = 0;
  double collision_radius_m = 0;   ///< The vehicle stops this far from a surface.
  double range_sigma_m = 0;        ///< σ_r of the sonar ranges.
  double dropout_probability = 0;  ///< Chance that a beam that hit returns nothing.
  /// How dead reckoning's error over a submap (Ψ) builds up: kPerSubmap (the paper's simulation)
  /// adds it as one step between submaps, kContinuous as DVL and AHRS random walks.
  SimDrift drift_model = SimDrift::kPerSubmap;
  double dvl_bias_fraction = 0;  ///< kContinuous: share of Ψ's x/y variance given to the DVL bias.
  double yaw_white_fraction = 0;  ///< Share of Ψ's heading variance given to white AHRS noise.
  /// Injected sensor faults, "kind:start_s:duration_s[:magnitude]" separated by commas
  /// (ParseSimFaults; docs/reliability.md); empty: none.
  std::string faults;
};

/// A sensor fault the simulator injects (hal.sim.faults).
enum class SimFaultKind : std::uint8_t {
  kDvlDropout,     ///< No DVL samples.
  kDvlLostLock,    ///< DVL samples without bottom lock (velocity invalid).
  kAhrsSpike,      ///< Every 10th attitude sample off by `magnitude` degrees (default 30).
  kDepthFrozen,    ///< The pressure sensor repeats its reading from the fault's start.
  kSonarBlackout,  ///< Scans without any return.
  kTimeJump,       ///< Every stamp from start_s on jumps `magnitude` s ahead (default 5).
  kOutOfOrder,     ///< Every other sample of each stream stamped before the previous one.
  kDuplicate,      ///< Every sample sent twice.
  kMalformed,      ///< Every 5th sample of each stream malformed (hal::sim::Malform).
};
inline constexpr std::size_t kSimFaultKindCount = 9;
struct SimFault {
  SimFaultKind kind = SimFaultKind::kDvlDropout;
  double start_s = 0, duration_s = 0;  ///< Simulated time from the start of the mission.
  double magnitude = 0;                ///< 0: the kind's default.
};
inline constexpr std::size_t kMaxSimFaults = 16;
struct SimFaults {
  std::array<SimFault, kMaxSimFaults> items{};
  std::size_t count = 0;
};
/// The fault of `kind` under way at `t_s` (simulated seconds from the start), or nullptr.
[[nodiscard]] const SimFault* ActiveFault(const SimFaults& faults, SimFaultKind kind,
                                          double t_s) noexcept;
/// Parses hal.sim.faults. On error, `error` says which entry is wrong and why (the caller names
/// the field).
[[nodiscard]] bool ParseSimFaults(std::string_view text, SimFaults& out, std::string& error);

/// How a log is replayed.
enum class ReplaySpeed : std::uint8_t { kFast, kRecorded };

/// hal: the sensor and command backend.
struct HalConfig {
  HalBackend backend = HalBackend::kSim;
  std::string world_file;  ///< Simulator world (relative to the working directory).
  std::uint64_t seed = 0;
  std::string replay_file;
  std::string dds_config_file;  ///< Cyclone DDS configuration (loopback only).
  std::uint64_t dds_domain_id = 0;
  ReplaySpeed replay_speed = ReplaySpeed::kFast;
  double water_density_kgm3 = 0;       ///< ρ for depth from pressure.
  double atmospheric_pressure_pa = 0;  ///< Pressure at the surface.
  // The vehicle's nominal sensor rates (the sonar's is hal.sonar.rate_hz): what the simulator
  // produces and what a live vehicle is expected to deliver.
  double dvl_rate_hz = 0;
  double attitude_rate_hz = 0;
  double depth_rate_hz = 0;
  double status_rate_hz = 0;
  SonarConfig sonar;
  SimConfig sim;
};

/// web: the read-only status endpoint.
struct WebConfig {
  bool enabled = true;
  std::string bind_address;  ///< An IP literal; 127.0.0.1 by default.
  std::uint64_t port = 0;    ///< 0 lets the system pick a free port.
  std::uint64_t threads = 0;
  std::uint64_t max_request_bytes = 0;   ///< Request line and headers; larger is refused (413).
  std::uint64_t request_timeout_ms = 0;  ///< A request must arrive within this.
};

/// The whole configuration of glossyd and the tools.
struct Config {
  MemoryConfig memory;
  CapacityConfig capacities;
  QueueConfig queues;
  MapConfig map;
  SlamConfig slam;
  SaliencyConfig saliency;
  PlannerConfig planner;
  PolicyConfig policy;
  FeaturesConfig features;
  LoopClosureConfig loop_closure;
  MissionConfig mission;
  HalConfig hal;
  WebConfig web;
};

/// One bad field: its JSON path ("map.volume_min_m[2]") and what is wrong with it.
struct ConfigError {
  std::string path;
  std::string message;
};

/// A loaded configuration, or every error found (never both).
struct LoadResult {
  std::optional<Config> config;
  std::vector<ConfigError> errors;

  [[nodiscard]] bool ok() const noexcept { return config.has_value(); }
  /// All errors, one per line, each starting with its path.
  [[nodiscard]] std::string Message() const;
};

/// What to load: the embedded default, then `file` (if not empty) merged over it, then each
/// "path=value" override in order. Values of overrides are JSON; anything that does not parse
/// as JSON is taken as a string.
struct LoadOptions {
  std::string file;
  std::vector<std::string> overrides;
};

/// Loads and validates a configuration. Unknown keys, wrong types, out-of-range values and
/// inconsistent fields are all reported, each with its path and the source of its value.
[[nodiscard]] LoadResult LoadConfig(const LoadOptions& options);

/// The embedded config/default.json text.
[[nodiscard]] std::string_view DefaultConfigJson() noexcept;

/// Every field path the configuration has, in declaration order.
[[nodiscard]] std::vector<std::string> FieldPaths();

/// One field of the schema: its path, JSON type and admissible values.
struct FieldInfo {
  std::string path;
  std::string type;     ///< "integer", "number", "array[3]", "boolean", "string", "choice"
  std::string allowed;  ///< "[1, 65536]", "ours | no_revisit | …", "" for free strings
};

/// The schema, in declaration order (what `glossy config schema` prints).
[[nodiscard]] std::vector<FieldInfo> Schema();

/// The configuration as indented JSON (a complete, loadable file).
[[nodiscard]] std::string ToJsonString(const Config& config, int indent = 2);

/// FNV-1a 64-bit hash of the configuration's compact JSON form (log headers use it).
[[nodiscard]] std::uint64_t ConfigHash(const Config& config);

/// Name of a policy method as written in the configuration ("ours").
[[nodiscard]] std::string_view PolicyMethodName(PolicyMethod m) noexcept;
/// Name of a HAL backend as written in the configuration ("sim").
[[nodiscard]] std::string_view HalBackendName(HalBackend b) noexcept;

}  // namespace glossy::config
