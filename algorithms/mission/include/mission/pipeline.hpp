// SPDX-License-Identifier: MIT
// The mission pipeline (ARCHITECTURE.md §1, Fig. 1 and Algorithm 1 of the paper) as one
// deterministic object with no threads inside. The front end takes every sensor sample (dead
// reckoning; each sonar scan into the current submap: its points in the base frame and its
// observations for the submap's map); after scans_per_submap scans the submap closes. The back
// end then runs once per closed submap, each stage timed: features and words, GloSSy, pose-graph
// update (XYH odometry Ψ, ZPR absolute Φ) and Σ_r, loop closures (and the update they need),
// global-map fusion, policy (Algorithm 1) and planner. Its result is a trajectory command for the
// vehicle (world positions, in the estimated world frame), and events that say what
// happened and why. Everything lives in the memory plan's arenas (AddToPlan names and sizes
// them); after start-up the per-scan path allocates nothing and does not depend on how many
// submaps exist.
//
// The front end (OnSample) and the back end (Start, RunBackEnd) may run on two threads: each
// owns its own state, and closed submaps pass from one to the other through their records,
// counted by two atomics (closed, processed) with at most `submap_queue_depth` closed and not yet
// processed. The back end never reads dead reckoning: what it needs of the front end (the stamp
// and the dead-reckoning pose when the submap closed) travels in the record.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "alloc/fixed_vector.hpp"
#include "alloc/memory_plan.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"
#include "features/cloud_bundle.hpp"
#include "features/describe.hpp"
#include "geometry/se3.hpp"
#include "hal/messages.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"
#include "mission/loop_closure.hpp"
#include "nav/dead_reckoning.hpp"
#include "planning/collision.hpp"
#include "planning/nbv.hpp"
#include "policy/policy.hpp"
#include "saliency/glossy.hpp"
#include "saliency/vocabulary.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"
#include "status/history.hpp"
#include "status/snapshot.hpp"
#include "submap/submap_builder.hpp"

namespace glossy::mission {

/// Everything the pipeline is built from (PipelineOptionsFromConfig).
struct PipelineOptions {
  std::size_t scans_per_submap = 100;
  submap::Anchor anchor = submap::Anchor::kMiddle;  ///< slam.submap_anchor.
  std::size_t beams_per_scan = 96;
  std::size_t max_submaps = 200;
  /// Closed submaps the back end may have waiting (the one it works on included):
  /// queues.submap_depth.
  std::size_t submap_queue_depth = 2;
  std::size_t max_factors = 1200;
  std::size_t max_factor_blocks = 12000;
  std::size_t max_keypoints = 512;
  std::size_t dictionary_size = 50;
  slam::Vec3 odometry_xyh_variance = slam::Vec3::Zero();  ///< Ψ.
  slam::Vec3 absolute_zpr_variance = slam::Vec3::Zero();  ///< Φ.
  slam::Vec6 prior_variances = slam::Vec6::Zero();        ///< Σ_0 (translation, rotation).
  /// Sensor faults: Ψ (x, y) grows by (σ · held seconds)² and Φ (z) by (σ · frozen-depth
  /// seconds)² (slam.degraded_velocity_sigma_mps); dead reckoning's own handling of them.
  double degraded_velocity_sigma_mps = 0;
  nav::FaultOptions dead_reckoning;
  Eigen::Vector3d vehicle_box_m = Eigen::Vector3d::Zero();
  double refusion_tolerance_m = 0.05, refusion_tolerance_rad = 0.01;
  std::size_t initial_free_space_submaps = 0;  ///< Then GlobalMap::ReleaseInitialFreeSpace.
  mapping::GlobalMapOptions map;               ///< initial_free_center_m is set from `start_m`.
  planning::NbvOptions nbv;
  policy::PolicyOptions policy;
  LoopClosureOptions loop_closure;
  features::DescribeOptions describe;
  bool loop_closures = true;                          ///< False for dead_reckoning.
  Eigen::Vector3d start_m = Eigen::Vector3d::Zero();  ///< Where dead reckoning starts (x, y).
};

/// The options from the configuration; `start_m` is the vehicle's start in the world frame
/// (the simulator's world start, or the mission origin).
[[nodiscard]] PipelineOptions PipelineOptionsFromConfig(const config::Config& c,
                                                        const Eigen::Vector3d& start_m);

/// A stage of the back end, in order.
enum class Stage : std::uint8_t {
  kFeatures = 0,
  kSaliency,
  kPoseGraph,
  kLoopClosures,
  kMap,
  kPolicy,
};
inline constexpr std::size_t kStageCount = 6;
/// "features", "saliency", "pose_graph", "loop_closures", "map", "policy".
[[nodiscard]] std::string_view StageName(Stage s) noexcept;

/// Wall-clock time of a stage over the closed submaps (not part of any deterministic output).
struct StageTime {
  double last_ms = 0, mean_ms = 0, max_ms = 0, total_ms = 0;
  std::uint64_t runs = 0;
  void Add(double ms) noexcept;
};

/// A closed submap as the back end left it.
struct SubmapRecord {
  std::uint32_t index = 0;
  std::int64_t base_stamp_us = 0;
  std::uint32_t scans = 0;
  geometry::Pose3 dr_base;  ///< Dead-reckoning pose at the base scan (the odometry's input).
  /// The submap map's frame (its first scan, where its scans were inserted) in the base frame.
  geometry::Pose3 map_in_base;
  std::span<const Eigen::Vector3f> points;   ///< Returns in the base frame.
  std::span<const std::uint32_t> scan_ends;  ///< points.size() after each scan.
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
  std::uint32_t keypoints = 0, descriptors = 0, words = 0;
  // Front end, at the scan that closed the submap: its stamp, dead reckoning then (for the
  // decision), and the sensor samples taken so far.
  std::int64_t close_stamp_us = 0;
  geometry::Pose3 dr_close;
  std::uint64_t samples = 0;
  // Dead reckoning's fault figures at the base scan (cumulative): seconds with a held velocity,
  // seconds of frozen depth.
  double hold_at_base_s = 0, frozen_at_base_s = 0;
};

/// What the back end did for one closed submap.
struct SubmapEvent {
  std::uint32_t index = 0;
  std::int64_t base_stamp_us = 0;
  std::uint32_t points = 0, keypoints = 0, descriptors = 0, words = 0;
  double glossy_score = 0;          ///< S_G of this submap right after it was added.
  double s_g_min = 0, s_g_max = 0;  ///< Over all submaps then.
  std::size_t loop_attempts = 0, loop_accepted = 0;
  double chi2 = 0;  ///< Of the whole graph after the update(s).
  /// Since the previous base: seconds dead reckoning held the velocity (no DVL lock or no DVL
  /// samples) and seconds the depth sensor was frozen; Ψ and Φ of this submap grew with them.
  double dvl_hold_s = 0, depth_frozen_s = 0;
  double d_opt = 0, u_r = 0;
  slam::Mat3 sigma_r = slam::Mat3::Zero();
  geometry::Pose3 estimate;      ///< Base pose after the update(s).
  std::size_t moved_or_new = 0;  ///< FuseAll batch: submaps moved or new.
  mapping::MapCounts map;
};

/// Receives the back end's events (glossyd writes them as JSON lines; tests check them).
class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void OnSubmap(const SubmapEvent& e) = 0;
  virtual void OnLoopAttempt(const LoopAttempt& a) = 0;
  virtual void OnDecision(const policy::Decision& d) = 0;
};

/// The result of one back-end run.
struct BackEndResult {
  policy::Action action = policy::Action::kExplore;
  bool send = false;          ///< `command` holds a new trajectory for the vehicle.
  hal::Trajectory command{};  ///< World positions (the estimated world frame).
};

/// The pipeline.
class Pipeline {
 public:
  Pipeline() = default;
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  /// Adds the pipeline's lines to `plan` (each component by its own RequiredBytes) and its
  /// heap bounds (the OctoMap mirror and key space, the vocabulary).
  [[nodiscard]] static Status AddToPlan(const PipelineOptions& o, alloc::MemoryPlan& plan);
  /// Takes every component's storage from the plan's lines (reserved, not yet sealed) and the
  /// vocabulary (kept by reference: it must outlive the pipeline).
  [[nodiscard]] Status Init(const PipelineOptions& o, alloc::MemoryPlan& plan,
                            const saliency::Vocabulary& vocabulary);
  /// Events go to `sink` (nullptr: none).
  void SetEventSink(EventSink* sink) noexcept { sink_ = sink; }

  /// Front end: one sensor sample. Returns true when this sample closed a submap: the back end
  /// has work (RunBackEnd, on this thread before the next sample in lockstep, or on its own).
  /// Scans are refused (counted) while submap_queue_depth closed submaps wait for the back end.
  bool OnSample(const hal::SensorSample& s) noexcept;
  /// Front end: true once dead reckoning has attitude, depth and DVL.
  [[nodiscard]] bool Ready() const noexcept { return dr_.Ready(); }
  /// Any thread: the first plan is due (the front end became ready) and not made yet.
  [[nodiscard]] bool StartPending() const noexcept {
    return start_ready_.load(std::memory_order_acquire) &&
           !started_.load(std::memory_order_acquire);
  }
  /// Back end: the first plan, before any submap (from the initial free space), from the pose at
  /// the sample that made the front end ready. Call once StartPending().
  [[nodiscard]] Result<BackEndResult> Start();
  /// Back end: the oldest closed submap not processed yet (call while Backlog() > 0).
  [[nodiscard]] Result<BackEndResult> RunBackEnd();

  /// Any thread: closed submaps.
  [[nodiscard]] std::uint32_t Submaps() const noexcept {
    return closed_.load(std::memory_order_acquire);
  }
  /// Any thread: closed submaps the back end has finished (or failed on).
  [[nodiscard]] std::uint32_t Processed() const noexcept {
    return processed_.load(std::memory_order_acquire);
  }
  /// Any thread: closed submaps waiting for the back end, the one it works on included.
  [[nodiscard]] std::uint32_t Backlog() const noexcept {
    const std::uint32_t processed = Processed();  // first: it never passes closed
    return Submaps() - processed;
  }
  /// Back end (or once it is idle): closed submaps that have a pose estimate (all processed
  /// ones unless the back end failed).
  [[nodiscard]] std::uint32_t Estimated() const noexcept {
    return static_cast<std::uint32_t>(std::min<std::size_t>(Processed(), graph_.num_variables()));
  }
  /// Any thread: true once a back-end stage failed: no further sample or submap is taken.
  [[nodiscard]] bool Failed() const noexcept { return failed_.load(std::memory_order_acquire); }
  /// The closed submaps' records (the back end fills in keypoints and words of the processed ones).
  [[nodiscard]] std::span<const SubmapRecord> Records() const noexcept {
    return std::span<const SubmapRecord>(records_).first(Submaps());
  }
  /// Front end: the submap the current scans go into (scans so far; its index is Submaps()).
  [[nodiscard]] std::uint32_t ScansInCurrent() const noexcept { return scans_in_current_; }
  /// Front end: the submap hand-over as a bounded queue (capacity submap_queue_depth, used =
  /// backlog, high water, overflows = SubmapsRefused).
  [[nodiscard]] alloc::ResourceStats SubmapQueue() const noexcept;
  /// Base-pose estimate of closed submap i.
  [[nodiscard]] const geometry::Pose3& Estimate(std::uint32_t i) const noexcept {
    return graph_.value(i);
  }
  /// Correction from the dead-reckoning frame to the estimated world frame (latest submap).
  [[nodiscard]] const geometry::Pose3& Correction() const noexcept { return correction_; }
  /// Front end: dead reckoning (its fault counters: lost lock, spikes, frozen depth).
  [[nodiscard]] const nav::DeadReckoning& Navigation() const noexcept { return dr_; }
  /// Front end: dead reckoning now.
  [[nodiscard]] geometry::Pose3 DeadReckoningAt(std::int64_t stamp_us) const noexcept {
    return dr_.Pose3At(stamp_us);
  }
  [[nodiscard]] const slam::PoseGraph& Graph() const noexcept { return graph_; }
  [[nodiscard]] const mapping::GlobalMap& Map() const noexcept { return map_; }
  [[nodiscard]] mapping::GlobalMap& Map() noexcept { return map_; }
  [[nodiscard]] const saliency::GlossyIndex& Index() const noexcept { return index_; }
  [[nodiscard]] const LoopCloser& Loops() const noexcept { return loops_; }
  [[nodiscard]] const policy::Policy& Policy() const noexcept { return policy_; }
  [[nodiscard]] const planning::NbvPlanner& Planner() const noexcept { return planner_; }
  [[nodiscard]] double LastUr() const noexcept { return u_r_; }
  [[nodiscard]] const StageTime& Timing(Stage s) const noexcept {
    return timing_[static_cast<std::size_t>(s)];
  }
  /// Scans whose returns did not fit (counted; never silent).
  [[nodiscard]] std::uint64_t DroppedReturns() const noexcept { return builder_.DroppedReturns(); }
  /// Scans before dead reckoning was ready (not mapped).
  [[nodiscard]] std::uint64_t ScansBeforeReady() const noexcept { return scans_before_ready_; }
  /// Submaps the pipeline could not take (capacities.max_submaps reached, or the back end had
  /// not taken the last one yet), counted once per run of refused scans.
  [[nodiscard]] std::uint64_t SubmapsRefused() const noexcept { return submaps_refused_; }
  /// Front end: scans refused for the same reasons (every one of them).
  [[nodiscard]] std::uint64_t ScansRefused() const noexcept { return scans_refused_; }
  /// Front end: scans without any return (not inserted into the submap's map).
  [[nodiscard]] std::uint64_t BlankScans() const noexcept { return blank_scans_; }
  /// Scans in a row without any return, up to the last one (0: it had one).
  [[nodiscard]] std::uint64_t BlankScansInRow() const noexcept { return blank_in_row_; }
  /// Front end: scans that went into a submap.
  [[nodiscard]] std::uint64_t ScansTaken() const noexcept { return scans_; }

  /// Back end: fills its part of the status snapshot (not the progress).
  void FillSnapshot(status::Snapshot& s) const noexcept;
  /// Back end: the capacities' use and rules into `out` (at most its size); returns how many.
  /// Part of FillSnapshot; metrics.json has them too.
  std::uint32_t FillCapacities(std::span<status::Capacity> out) const noexcept;
  /// Front end: fills only what changes with every scan: submaps, scans, mission time.
  void FillProgress(status::Snapshot& s) const noexcept;
  /// Brings the per-submap history up to date: call after each back end. Appends the submaps
  /// closed since the last call (with the figures as they are now) and refreshes every kept
  /// submap's estimated base pose (loop closures move them).
  void FillHistory(status::History& h) const noexcept;
  /// Reports the heap its libraries hold now against the plan's heap bounds (map.octree,
  /// map.octomap_keys, saliency.vocabulary): call after each back end.
  void RecordHeapUse(alloc::MemoryPlan& plan) const noexcept;
  /// Draws the global map's occupied voxels from above.
  void FillTopView(status::TopView& v) const noexcept;

 private:
  Status UpdateGraph(const SubmapRecord& r, SubmapEvent& e);
  // solver_.Update, once more when the factor's blocks did not suffice (the second is a batch
  // step with a fresh ordering); records the blocks used.
  Result<slam::UpdateSummary> UpdateSolver();
  Status CloseLoops(const SubmapRecord& r, SubmapEvent& e);
  void FuseMap(SubmapEvent& e);
  Result<BackEndResult> Decide(std::int64_t stamp_us, const geometry::Pose3& dr_now,
                               std::uint32_t behind);
  Result<BackEndResult> RunStages();
  void Describe(SubmapRecord& r, std::span<std::uint32_t> words_out, std::size_t& words);

  PipelineOptions options_;
  const saliency::Vocabulary* vocabulary_ = nullptr;
  EventSink* sink_ = nullptr;
  bool initialized_ = false;
  // Front end.
  nav::DeadReckoning dr_;
  submap::SubmapBuilder builder_;
  std::span<mapping::SubmapMap> maps_;  // constructed in the arena, destroyed by ~Pipeline
  std::size_t maps_constructed_ = 0;
  std::span<Eigen::Vector3f> point_pool_;
  std::span<std::uint32_t> scan_end_pool_;  // scans_per_submap per submap
  // Slot i is the front end's until closed_ passes i, then the back end's.
  std::span<SubmapRecord> records_;
  std::span<SubmapCloud> clouds_;
  geometry::Pose3 base_inverse_;  // of the current submap's first scan (its map's frame)
  double anchor_hold_s_ = 0, anchor_frozen_s_ = 0;  // dead reckoning's at the anchor scan
  std::uint32_t scans_in_current_ = 0;
  std::atomic<std::uint32_t> closed_{0};     // written by the front end (release)
  std::atomic<std::uint32_t> processed_{0};  // written by the back end (release)
  std::atomic<bool> failed_{false};          // written by the back end
  bool refusing_ = false;  // scans are being refused (a refused submap is counted once)
  std::uint64_t scans_before_ready_ = 0;
  std::uint64_t submaps_refused_ = 0;
  std::uint64_t scans_refused_ = 0;
  std::uint64_t blank_scans_ = 0;
  std::uint64_t blank_in_row_ = 0;
  std::uint64_t samples_ = 0;
  std::uint32_t backlog_high_water_ = 0;
  // The first plan's inputs, set by the front end before start_ready_ (release).
  std::int64_t start_stamp_us_ = 0;
  geometry::Pose3 start_dr_;
  std::atomic<bool> start_ready_{false};
  // Back end.
  features::CloudBundle bundle_;
  std::span<std::uint64_t> word_bits_;
  std::span<std::uint32_t> words_;
  saliency::GlossyIndex index_;
  slam::PoseGraph graph_;
  slam::PoseGraphSolver solver_;
  LoopCloser loops_;
  mapping::GlobalMap map_;
  alloc::FixedVector<mapping::SubmapAt> batch_;
  std::unique_ptr<planning::CollisionChecker> cc_;  // made once by Init (FCL's objects)
  planning::NbvPlanner planner_;
  policy::Policy policy_;
  alloc::FixedVector<geometry::Pose3> bases_;
  alloc::FixedVector<policy::Sweep> sweeps_;  // each submap's sweep, for revisits
  geometry::Pose3 correction_;                // estimated world ← dead-reckoning frame
  double u_r_ = 0, d_opt_ = 0;
  slam::Mat3 sigma_r_ = slam::Mat3::Zero();
  slam::Mat6 sigma_r_tangent_ = slam::Mat6::Zero();  // the newest pose's 6 × 6 marginal
  std::uint32_t trajectory_id_ = 0;
  LoopAttempt last_attempt_{};
  bool has_last_attempt_ = false;
  // One submap's loop-closure attempts, held until the solver took the accepted ones
  // (loop_closure.max_candidates is at most 64).
  std::array<LoopAttempt, 64> attempts_{};
  std::uint64_t factor_blocks_refused_ = 0;  // closures refused, and a chain update that failed
  std::uint64_t factor_blocks_high_water_ = 0;
  std::uint64_t factor_blocks_used_ = 0;  // after the last successful update
  std::array<StageTime, kStageCount> timing_{};
  std::int64_t first_stamp_us_ = -1, last_stamp_us_ = 0;
  std::uint64_t scans_ = 0;
  policy::Action last_action_ = policy::Action::kExplore;
  std::atomic<bool> started_{false};  // written by the back end
};

}  // namespace glossy::mission
