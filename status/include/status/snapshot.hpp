// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>

#include "alloc/resource_stats.hpp"

namespace glossy::status {

/// A short name held inline ("slam.graph", "sonar"); longer text is cut. Trivially copyable, so
/// snapshots can be copied word by word.
struct Name {
  static constexpr std::size_t kCapacity = 39;
  std::array<char, kCapacity + 1> text{};

  /// Sets the name to `s`, cut to kCapacity characters.
  void Set(std::string_view s) noexcept;
  /// The name as a view.
  [[nodiscard]] std::string_view view() const noexcept;
};

/// A count with the name of what it counts (a rejection reason, a stage).
struct NamedCount {
  Name name;
  std::uint64_t count = 0;
};

/// What the mission is doing (Algorithm 1's branch).
enum class Mode : std::uint8_t { kStarting, kExplore, kRevisit, kHold, kDone };

/// Returns "starting", "explore", "revisit", "hold" or "done".
[[nodiscard]] std::string_view ModeName(Mode mode) noexcept;

/// The mission as a whole.
struct Mission {
  Name method;       ///< "ours", "no_revisit", "random_revisit", "dead_reckoning".
  Name hal_backend;  ///< "sim", "replay", "dds".
  Mode mode = Mode::kStarting;
  std::uint32_t submaps = 0;            ///< Closed submaps.
  std::uint64_t scans = 0;              ///< Sonar scans taken into submaps.
  double elapsed_s = 0;                 ///< Mission time (sensor clock).
  std::uint64_t deadline_overruns = 0;  ///< Back ends that took longer than their deadline.
  std::uint32_t target_submaps = 0;     ///< The mission ends after this many (mission.submaps).
  double deadline_s = 0;  ///< Per submap: its duration at the sonar rate (wall clock).
  double back_end_last_s = 0, back_end_max_s = 0;  ///< Wall-clock time of whole back ends.
  Name end_reason;  ///< Why it ended ("submaps", "signal", ...); empty while running.
};

/// The current pose uncertainty (Eq. 4, 5).
struct Uncertainty {
  double d_sigma_r = 0;                 ///< D(Σ_r) = det(Σ_r)^(1/3), world-frame XYH.
  double d_sigma_allow = 0;             ///< D(Σ_allow).
  double u_r = 0;                       ///< U_r = D(Σ_r) / D(Σ_allow); a revisit is due when > 1.
  std::array<double, 9> sigma_r_xyh{};  ///< Σ_r, row-major 3 x 3.
};

/// One revisit candidate of a decision (Eq. 6, 7).
struct RevisitCandidate {
  std::uint32_t submap_id = 0;
  double glossy_score = 0;  ///< S_s.
  double u_k = 0;           ///< Normalised propagated uncertainty.
  double gain_k = 0;        ///< Normalised information gain along the path.
  double p_k = 0;           ///< -(α U_k - (1 - α) Gain_k).
  double path_length_m = 0;
  bool chosen = false;
};

/// The last revisit decision: every candidate, which was chosen, or why none was.
struct RevisitDecision {
  static constexpr std::size_t kMaxCandidates = 16;  ///< policy.revisit_candidates is at most 16.
  bool made = false;                                 ///< False until the first decision.
  std::uint32_t at_submap = 0;                       ///< Submap count when it was made.
  std::uint32_t count = 0;                           ///< Candidates used of `candidates`.
  std::array<RevisitCandidate, kMaxCandidates> candidates{};
  Name none_reason;  ///< Empty when a candidate was chosen.
};

/// Loop-closure attempts (§4.6) and the last one's ICP figures.
struct LoopClosures {
  static constexpr std::size_t kMaxReasons = 8;
  std::uint64_t attempted = 0;
  std::uint64_t accepted = 0;
  std::uint32_t reason_count = 0;  ///< Used entries of `rejected`.
  std::array<NamedCount, kMaxReasons> rejected{};
  bool has_last = false;
  struct Last {
    std::uint32_t from_submap = 0, to_submap = 0;
    bool accepted = false;
    Name reason;  ///< Why it was rejected (empty when accepted).
    double rmse_m = 0, inlier_ratio = 0, degeneracy = 0, chi2 = 0;
    std::uint32_t iterations = 0;
  } last;
};

/// The global map's coverage.
struct Map {
  std::uint64_t known_voxels = 0, occupied_voxels = 0, free_voxels = 0;
  double observed_fraction = 0;  ///< Of the volume unknown at the start (Fig. 10b).
};

/// One line of the memory plan or one heap bound.
struct MemoryLine {
  Name name;
  bool heap = false;           ///< A heap bound (counted, not carved).
  alloc::ResourceStats stats;  ///< Bytes: capacity, used, high-water, refused.
};

/// One bounded queue.
struct Queue {
  Name name;
  alloc::ResourceStats stats;  ///< Items: capacity, depth, high-water, dropped.
};

/// A sensor fault as the mission sees it (docs/reliability.md, "Sensor faults").
struct Fault {
  Name name;                ///< "dvl_hold", "depth_frozen", "attitude_spikes", ...
  bool active = false;      ///< Under way now.
  std::uint64_t count = 0;  ///< Samples it concerned so far (its unit in docs/status-api.md).
  double seconds = 0;       ///< Time it lasted so far (0 where it has no duration).
};
/// One of the mission's fixed capacities (capacities.*) and what happens when it is full.
struct Capacity {
  Name name;                   ///< "factors", "factor_blocks", ...
  Name rule;                   ///< What the mission does when it is full (docs/reliability.md).
  alloc::ResourceStats stats;  ///< Capacity, use, high-water, refused (items of its kind).
};
/// One back-end stage's timing (per closed submap).
struct StageTiming {
  Name name;
  double last_ms = 0, mean_ms = 0, max_ms = 0;
  std::uint64_t runs = 0;
};

/// One sensor stream's health.
struct StreamHealth {
  static constexpr std::size_t kMaxReasons = 8;
  Name name;
  double age_s = -1;  ///< Since the last accepted sample (-1: none yet).
  std::uint64_t accepted = 0;
  std::uint64_t missed = 0;  ///< By sequence-number gaps.
  std::uint32_t reason_count = 0;
  std::array<NamedCount, kMaxReasons> rejected{};
};

/// Everything the status endpoint shows, as one trivially copyable value.
struct Snapshot {
  static constexpr std::size_t kMaxMemoryLines = 32;
  static constexpr std::size_t kMaxQueues = 12;
  static constexpr std::size_t kMaxStages = 12;
  static constexpr std::size_t kMaxStreams = 8;
  static constexpr std::size_t kMaxCapacities = 8;
  static constexpr std::size_t kMaxFaults = 8;

  std::uint64_t version = 0;  ///< Set by the publisher: 1 for the first publish, then +1.
  Mission mission;
  Uncertainty uncertainty;
  RevisitDecision decision;
  LoopClosures loop_closures;
  Map map;
  std::uint32_t memory_count = 0;
  std::array<MemoryLine, kMaxMemoryLines> memory{};
  std::uint64_t heap_allocations_after_seal = 0;
  std::uint32_t queue_count = 0;
  std::array<Queue, kMaxQueues> queues{};
  std::uint32_t stage_count = 0;
  std::array<StageTiming, kMaxStages> stages{};
  std::uint32_t stream_count = 0;
  std::array<StreamHealth, kMaxStreams> streams{};
  std::uint32_t capacity_count = 0;
  std::array<Capacity, kMaxCapacities> capacities{};
  std::uint32_t fault_count = 0;
  std::array<Fault, kMaxFaults> faults{};
};

static_assert(std::is_trivially_copyable_v<Snapshot>, "snapshots are copied word by word");

}  // namespace glossy::status
