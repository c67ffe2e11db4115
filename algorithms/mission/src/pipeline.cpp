// SPDX-License-Identifier: MIT
#include "mission/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <new>
#include <numbers>

#include "alloc/assert.hpp"
#include "alloc/checked_size.hpp"
#include "geometry/projections.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/from_config.hpp"
#include "mission/from_config.hpp"
#include "planning/from_config.hpp"
#include "slam/uncertainty.hpp"

namespace glossy::mission {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) noexcept {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// A vocabulary of `words` SHOT352 words: the heap it holds (planned, then reported).
alloc::CheckedSize VocabularyBytes(std::size_t words) noexcept {
  return alloc::CheckedSize(words) * features::kShotSize * sizeof(float);
}

// The planning pose of a rigid pose: position and heading (a hovering vehicle).
planning::PlanPose ToPlan(const geometry::Pose3& x) noexcept {
  return {x.t, geometry::WorldXYH(x)[2]};
}

geometry::Pose3 FromPlan(const planning::PlanPose& p) noexcept {
  return {geometry::FromEulerZYX(0, 0, p.yaw_rad), p.position};
}

constexpr std::array<std::string_view, kStageCount> kStageNames = {
    "features", "saliency", "pose_graph", "loop_closures", "map", "policy"};

// The arena lines of the pipeline (AddToPlan and Init agree through these names).
constexpr const char* kStore = "mission.store";
constexpr const char* kBuilder = "submap.builder";
constexpr const char* kSubmapMaps = "map.submaps";
constexpr const char* kFeatures = "features.bundle";
constexpr const char* kIndex = "saliency.index";
constexpr const char* kLoops = "registration.loops";
constexpr const char* kGraph = "slam.graph";
constexpr const char* kSolver = "slam.solver";
constexpr const char* kGlobal = "map.global";
constexpr const char* kPlanner = "planner.rrt";
constexpr const char* kPolicy = "policy";

std::size_t PointsPerSubmap(const PipelineOptions& o) noexcept {
  return (alloc::CheckedSize(o.scans_per_submap) * o.beams_per_scan).value();
}

mapping::SubmapMapCapacity SubmapCapacity(const PipelineOptions& o) noexcept {
  return {(alloc::CheckedSize(2) * o.scans_per_submap).value(), PointsPerSubmap(o)};
}

// The per-submap records and views, the point pool, the fusion batch, the base poses and sweeps.
alloc::CheckedSize StoreBytes(const PipelineOptions& o) noexcept {
  using C = alloc::CheckedSize;
  const C n(o.max_submaps);
  return n * PointsPerSubmap(o) * sizeof(Eigen::Vector3f) +
         n * C(o.scans_per_submap) * sizeof(std::uint32_t) + n * sizeof(SubmapRecord) +
         n * sizeof(SubmapCloud) + n * sizeof(mapping::SubmapAt) + n * sizeof(geometry::Pose3) +
         n * sizeof(policy::Sweep) + C(7 * 64);
}

alloc::CheckedSize SubmapMapsBytes(const PipelineOptions& o) noexcept {
  using C = alloc::CheckedSize;
  return C(o.max_submaps) * (C(mapping::SubmapMap::RequiredBytes(SubmapCapacity(o))) +
                             sizeof(mapping::SubmapMap)) +
         C(64);
}

alloc::CheckedSize FeatureBytes(const PipelineOptions& o) noexcept {
  using C = alloc::CheckedSize;
  return C(features::CloudBundle::RequiredBytes(PointsPerSubmap(o), o.max_keypoints)) +
         C((o.dictionary_size + 63) / 64) * 8 + C(o.dictionary_size) * 4 + C(2 * 64);
}

}  // namespace

std::string_view StageName(Stage s) noexcept { return kStageNames[static_cast<std::size_t>(s)]; }

void StageTime::Add(double ms) noexcept {
  last_ms = ms;
  total_ms += ms;
  ++runs;
  mean_ms = total_ms / static_cast<double>(runs);
  max_ms = std::max(max_ms, ms);
}

PipelineOptions PipelineOptionsFromConfig(const config::Config& c, const Eigen::Vector3d& start_m) {
  PipelineOptions o;
  const auto& cap = c.capacities;
  o.scans_per_submap = cap.scans_per_submap;
  o.anchor = SubmapAnchorFromConfig(c);
  o.beams_per_scan = cap.beams_per_scan;
  o.max_submaps = cap.max_submaps;
  o.submap_queue_depth = c.queues.submap_depth;
  o.degraded_velocity_sigma_mps = c.slam.degraded_velocity_sigma_mps;
  o.dead_reckoning = DeadReckoningFaultsFromConfig(c);
  o.max_factors = cap.max_factors;
  o.max_factor_blocks = cap.max_factor_blocks;
  o.max_keypoints = cap.max_keypoints_per_submap;
  o.dictionary_size = c.saliency.dictionary_size;
  const auto v3 = [](const config::Vec3& v) { return slam::Vec3(v[0], v[1], v[2]); };
  o.odometry_xyh_variance = v3(c.slam.odometry_xyh_variance);
  o.absolute_zpr_variance = v3(c.slam.absolute_zpr_variance);
  o.prior_variances << slam::Vec3::Constant(c.slam.prior_position_variance_m2),
      slam::Vec3::Constant(c.slam.prior_rotation_variance_rad2);
  o.vehicle_box_m = v3(c.planner.vehicle_box_m);
  o.refusion_tolerance_m = c.map.refusion_tolerance_m;
  o.initial_free_space_submaps = c.map.initial_free_space_submaps;
  o.refusion_tolerance_rad = c.map.refusion_tolerance_rad;
  o.map = mapping::MapOptionsFromConfig(c, start_m);
  o.nbv = planning::NbvOptionsFromConfig(c);
  o.policy = policy::PolicyOptionsFromConfig(c);
  o.loop_closure = LoopClosureOptionsFromConfig(c);
  o.describe = DescribeOptionsFromConfig(c);
  o.loop_closures = c.policy.method != config::PolicyMethod::kDeadReckoning;
  o.start_m = start_m;
  return o;
}

Pipeline::~Pipeline() {
  for (std::size_t i = 0; i < maps_constructed_; ++i) maps_[i].~SubmapMap();
}

Status Pipeline::AddToPlan(const PipelineOptions& o, alloc::MemoryPlan& plan) {
  using C = alloc::CheckedSize;
  const slam::PoseGraphSolver::Capacities solver{o.max_submaps, o.max_factors, o.max_factor_blocks};
  const std::size_t cells = mapping::GlobalMap::CellCount(o.map);
  // The planner's size is linear in the voxels (4 B each) plus its node capacity (bounded by
  // the schema): with fewer than 2^61 voxels it cannot wrap.
  const C planner = cells > alloc::kSizeOverflow / 8
                        ? C::Overflow()
                        : C(planning::NbvPlanner::RequiredBytes(o.nbv, cells));
  struct Line {
    const char* name;
    C bytes;
    const char* basis;
  };
  const Line lines[] = {
      {kBuilder, C(submap::SubmapBuilder::RequiredBytes(o.scans_per_submap, o.beams_per_scan)),
       "SubmapBuilder::RequiredBytes(scans_per_submap, beams_per_scan)"},
      {kStore, StoreBytes(o),
       "max_submaps x (scans_per_submap x (beams_per_scan x 12 B points + 4 B scan end) + "
       "records)"},
      {kSubmapMaps, SubmapMapsBytes(o),
       "max_submaps x SubmapMap::RequiredBytes(2 x scans_per_submap observations, "
       "scans_per_submap x beams_per_scan ranges)"},
      {kFeatures, FeatureBytes(o),
       "CloudBundle::RequiredBytes(scans_per_submap x beams_per_scan, "
       "max_keypoints_per_submap) + word set"},
      {kIndex, C(saliency::GlossyIndex::RequiredBytes(o.max_submaps, o.dictionary_size)),
       "GlossyIndex::RequiredBytes(max_submaps, dictionary_size): W_s, counts, postings"},
      {kLoops, C(LoopCloser::RequiredBytes(o.loop_closure, PointsPerSubmap(o), o.max_submaps)),
       "LoopCloser::RequiredBytes: a candidate's tree and normals, coarse cells per submap"},
      {kGraph, C(slam::PoseGraph::RequiredBytes(o.max_submaps, o.max_factors)),
       "PoseGraph::RequiredBytes(max_submaps, max_factors)"},
      {kSolver, C(slam::PoseGraphSolver::RequiredBytes(solver)),
       "PoseGraphSolver::RequiredBytes(max_submaps, max_factors, max_factor_blocks)"},
      {kGlobal, C(mapping::GlobalMap::RequiredBytes(o.map)),
       "GlobalMap::RequiredBytes(map volume / voxel_resolution_m, max_submaps)"},
      {kPlanner, planner, "NbvPlanner::RequiredBytes(rrt_max_nodes, map voxels)"},
      {kPolicy, C(policy::Policy::RequiredBytes(o.policy)),
       "Policy::RequiredBytes(max_submaps, rrt_max_nodes + 1 revisit poses)"},
  };
  for (const Line& line : lines) {
    GLOSSY_RETURN_IF_ERROR(plan.Add(line.name, line.bytes.value(), line.basis));
  }
  // Heap that OctoMap allocates itself, bounded by the map volume: the global map's mirror (the
  // previous one lives on in the collision checker while the next is built) and the key-space
  // tree and key ray the global map holds from construction; the vocabulary, read at start.
  GLOSSY_RETURN_IF_ERROR(plan.AddHeapBound(
      "map.octree", (C(2) * mapping::GlobalMap::OctreeBoundBytes(o.map)).value(),
      "2 x GlobalMap::OctreeBoundBytes(map volume): OctoMap mirror, every voxel known, unpruned"));
  GLOSSY_RETURN_IF_ERROR(plan.AddHeapBound("map.octomap_keys", mapping::GlobalMap::FixedHeapBytes(),
                                           "GlobalMap::FixedHeapBytes(): OctoMap key ray x 2"));
  GLOSSY_RETURN_IF_ERROR(plan.AddHeapBound("saliency.vocabulary",
                                           VocabularyBytes(o.dictionary_size).value(),
                                           "dictionary_size x 352 floats (read at start)"));
  return Status::Ok();
}

Status Pipeline::Init(const PipelineOptions& o, alloc::MemoryPlan& plan,
                      const saliency::Vocabulary& vocabulary) {
  if (initialized_) return Status::Error(ErrorCode::kFailedPrecondition, "pipeline: Init twice");
  if (vocabulary.size() != o.dictionary_size || vocabulary.dimension() != features::kShotSize) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "pipeline: the vocabulary has %zu words of dimension %zu; the "
                         "configuration asks for saliency.dictionary_size %zu SHOT352 words",
                         vocabulary.size(), vocabulary.dimension(), o.dictionary_size);
  }
  options_ = o;
  vocabulary_ = &vocabulary;
  // Every line AddToPlan added, looked up once.
  const char* const names[] = {kStore, kBuilder, kSubmapMaps, kFeatures, kIndex, kLoops,
                               kGraph, kSolver,  kGlobal,     kPlanner,  kPolicy};
  std::array<alloc::Arena*, std::size(names)> arenas{};
  for (std::size_t i = 0; i < arenas.size(); ++i) {
    arenas[i] = plan.Get(names[i]);
    if (arenas[i] == nullptr) {
      return Status::Error(ErrorCode::kFailedPrecondition,
                           "pipeline: the memory plan has no line %s (Pipeline::AddToPlan)",
                           names[i]);
    }
  }
  alloc::Arena& store = *arenas[0];
  alloc::Arena& builder = *arenas[1];
  alloc::Arena& submap_maps = *arenas[2];
  alloc::Arena& feature = *arenas[3];
  alloc::Arena& index = *arenas[4];
  alloc::Arena& loops = *arenas[5];
  alloc::Arena& graph = *arenas[6];
  alloc::Arena& solver = *arenas[7];
  alloc::Arena& global = *arenas[8];
  alloc::Arena& planner = *arenas[9];
  alloc::Arena& policy = *arenas[10];

  const std::size_t points = PointsPerSubmap(o);
  dr_ = nav::DeadReckoning(o.start_m.x(), o.start_m.y());
  dr_.Configure(o.dead_reckoning);
  GLOSSY_RETURN_IF_ERROR(builder_.Init(builder, o.scans_per_submap, o.beams_per_scan, o.anchor));
  GLOSSY_RETURN_IF_ERROR(store.AllocateInto(point_pool_, o.max_submaps * points));
  GLOSSY_RETURN_IF_ERROR(store.AllocateInto(scan_end_pool_, o.max_submaps * o.scans_per_submap));
  if (o.submap_queue_depth == 0) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "pipeline: queues.submap_depth must be at least 1");
  }
  GLOSSY_RETURN_IF_ERROR(store.AllocateInto(records_, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(store.AllocateInto(clouds_, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(batch_.Init(store, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(bases_.Init(store, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(sweeps_.Init(store, o.max_submaps));
  Result<std::span<mapping::SubmapMap>> raw = [&]() -> Result<std::span<mapping::SubmapMap>> {
    Result<void*> p = submap_maps.Allocate(o.max_submaps * sizeof(mapping::SubmapMap),
                                           alignof(mapping::SubmapMap));
    if (!p.ok()) return p.status();
    return std::span<mapping::SubmapMap>(static_cast<mapping::SubmapMap*>(*p), o.max_submaps);
  }();
  if (!raw.ok()) return raw.status();
  maps_ = *raw;
  for (std::size_t i = 0; i < o.max_submaps; ++i) {
    new (&maps_[i]) mapping::SubmapMap(o.map.resolution_m);
    ++maps_constructed_;
    GLOSSY_RETURN_IF_ERROR(maps_[i].Init(submap_maps, SubmapCapacity(o)));
  }
  GLOSSY_RETURN_IF_ERROR(bundle_.Init(feature, points, o.max_keypoints));
  GLOSSY_RETURN_IF_ERROR(feature.AllocateInto(word_bits_, (o.dictionary_size + 63) / 64));
  GLOSSY_RETURN_IF_ERROR(feature.AllocateInto(words_, o.dictionary_size));
  GLOSSY_RETURN_IF_ERROR(index_.Init(index, o.max_submaps, o.dictionary_size));
  GLOSSY_RETURN_IF_ERROR(loops_.Init(loops, o.loop_closure, points, o.max_submaps));
  GLOSSY_RETURN_IF_ERROR(graph_.Init(graph, o.max_submaps, o.max_factors));
  GLOSSY_RETURN_IF_ERROR(solver_.Init(solver, {o.max_submaps, o.max_factors, o.max_factor_blocks}));
  GLOSSY_RETURN_IF_ERROR(map_.Init(global, o.map));
  cc_ = std::make_unique<planning::CollisionChecker>(o.vehicle_box_m);
  cc_->Update(map_);
  GLOSSY_RETURN_IF_ERROR(planner_.Init(planner, o.nbv, map_));
  GLOSSY_RETURN_IF_ERROR(policy_.Init(policy, o.policy));
  correction_ = geometry::Pose3{};
  initialized_ = true;
  return Status::Ok();
}

bool Pipeline::OnSample(const hal::SensorSample& s) noexcept {
  dr_.OnSample(s);
  ++samples_;
  if (initialized_ && dr_.Ready() && !start_ready_.load(std::memory_order_relaxed)) {
    // The first plan starts where the vehicle is at the sample that made dead reckoning ready.
    start_stamp_us_ = hal::StampOf(s);
    start_dr_ = dr_.Pose3At(start_stamp_us_);
    start_ready_.store(true, std::memory_order_release);
  }
  const auto* scan = std::get_if<hal::SonarScan>(&s);
  if (scan == nullptr || !initialized_ || Failed()) return false;
  if (first_stamp_us_ < 0) first_stamp_us_ = scan->stamp_us;
  last_stamp_us_ = scan->stamp_us;
  if (!dr_.Ready()) {
    ++scans_before_ready_;
    return false;
  }
  const std::size_t k = closed_.load(std::memory_order_relaxed);  // this thread writes it
  if (k >= options_.max_submaps ||
      k - processed_.load(std::memory_order_acquire) >= options_.submap_queue_depth) {
    // capacities.max_submaps reached, or submap_queue_depth submaps wait for the back end.
    if (scans_in_current_ == 0 && !refusing_) ++submaps_refused_;
    ++scans_refused_;
    refusing_ = true;
    return false;
  }
  refusing_ = false;
  const geometry::Pose3 vehicle = dr_.Pose3At(scan->stamp_us);
  if (scans_in_current_ == 0) {
    base_inverse_ = vehicle.Inverse();
  }
  if (scans_in_current_ == builder_.AnchorScan()) {
    anchor_hold_s_ = dr_.HoldSecondsAt(scan->stamp_us);
    anchor_frozen_s_ = dr_.DepthFrozenSeconds();
  }
  const bool closed = builder_.AddScan(*scan, vehicle);
  const geometry::Pose3 in_base = base_inverse_ * vehicle;
  // A scan without a single return says nothing: a blind (failed) sonar looks the same as open
  // water, and its beams would clear the map to max range through walls seen before.
  bool any_return = false;
  for (std::size_t b = 0; b < scan->fan.beam_count && !any_return; ++b)
    any_return = scan->range_m[b] != hal::SonarScan::kNoReturn;
  if (any_return) {
    (void)maps_[k].InsertScan(*scan, in_base * hal::MountPose(scan->fan));
    blank_in_row_ = 0;
  } else {
    ++blank_scans_;
    ++blank_in_row_;
  }
  (void)maps_[k].InsertVehicle(in_base, options_.vehicle_box_m);
  ++scans_in_current_;
  ++scans_;
  if (!closed) return false;
  const submap::Submap& m = builder_.Current();
  const std::size_t per = PointsPerSubmap(options_);
  const std::span<Eigen::Vector3f> slot = point_pool_.subspan(k * per, per);
  const std::size_t n = std::min(m.points.size(), per);
  std::copy_n(m.points.begin(), n, slot.begin());
  const std::span<std::uint32_t> ends =
      scan_end_pool_.subspan(k * options_.scans_per_submap, options_.scans_per_submap);
  // The slot holds scans_per_submap full scans, as the builder does: nothing is cut.
  const std::size_t scans = std::min(m.scan_ends.size(), ends.size());
  std::copy_n(m.scan_ends.begin(), scans, ends.begin());
  SubmapRecord& r = records_[k];
  r = SubmapRecord{};
  r.index = static_cast<std::uint32_t>(k);
  r.base_stamp_us = m.base_stamp_us;
  r.scans = m.scans;
  r.dr_base = m.base_pose;
  r.map_in_base = m.first_in_base;
  r.points = slot.first(n);
  r.scan_ends = ends.first(scans);
  r.viewpoint = m.mean_origin;
  r.close_stamp_us = scan->stamp_us;
  r.dr_close = vehicle;
  r.samples = samples_;
  r.hold_at_base_s = anchor_hold_s_;
  r.frozen_at_base_s = anchor_frozen_s_;
  clouds_[k] = SubmapCloud{r.points, r.viewpoint, r.scan_ends,
                           static_cast<std::uint32_t>(builder_.AnchorScan())};
  scans_in_current_ = 0;
  // The record and its cloud, points and map are the back end's from here on.
  closed_.store(static_cast<std::uint32_t>(k + 1), std::memory_order_release);
  backlog_high_water_ = std::max(backlog_high_water_, Backlog());
  return true;
}

void Pipeline::Describe(SubmapRecord& r, std::span<std::uint32_t> words_out, std::size_t& words) {
  std::fill(word_bits_.begin(), word_bits_.end(), 0ULL);
  words = 0;
  std::uint32_t descriptors = 0;
  const Result<std::size_t> n = features::Describe(
      bundle_, r.points, r.viewpoint, options_.describe, [&](const features::ShotDescriptor& d) {
        ++descriptors;
        const std::uint32_t w = vocabulary_->Assign(d);
        std::uint64_t& bits = word_bits_[w / 64];
        const std::uint64_t bit = 1ULL << (w % 64);
        if ((bits & bit) == 0) {
          bits |= bit;
          words_out[words++] = w;
        }
      });
  // A cloud too small or too flat for features has no words; GloSSy still counts the submap.
  r.keypoints = n.ok() ? static_cast<std::uint32_t>(bundle_.keypoints().size()) : 0;
  r.descriptors = descriptors;
  r.words = static_cast<std::uint32_t>(words);
  std::sort(words_out.begin(), words_out.begin() + static_cast<std::ptrdiff_t>(words));
}

Status Pipeline::UpdateGraph(const SubmapRecord& r, SubmapEvent& e) {
  const std::uint32_t k = r.index;
  geometry::Pose3 initial = r.dr_base;
  if (k > 0) {
    const SubmapRecord& prev = records_[k - 1];
    initial = graph_.value(k - 1) * (prev.dr_base.Inverse() * r.dr_base);
  }
  Result<std::uint32_t> v = graph_.AddVariable(initial);
  if (!v.ok()) return v.status();
  if (k == 0) {
    Result<slam::Factor> prior = slam::MakePrior(0, r.dr_base, options_.prior_variances);
    if (!prior.ok()) return prior.status();
    GLOSSY_RETURN_IF_ERROR(graph_.AddFactor(*prior));
  } else {
    const SubmapRecord& prev = records_[k - 1];
    // Dead reckoning held its velocity (no DVL) or its depth (frozen) for part of the interval:
    // what it says about the motion then is only as good as a constant-velocity guess.
    e.dvl_hold_s = std::max(0.0, r.hold_at_base_s - prev.hold_at_base_s);
    e.depth_frozen_s = std::max(0.0, r.frozen_at_base_s - prev.frozen_at_base_s);
    const double sigma = options_.degraded_velocity_sigma_mps;
    slam::Vec3 psi = options_.odometry_xyh_variance;
    const double held = (sigma * e.dvl_hold_s) * (sigma * e.dvl_hold_s);
    psi[0] += held;
    psi[1] += held;
    slam::Vec3 phi = options_.absolute_zpr_variance;
    phi[0] += (sigma * e.depth_frozen_s) * (sigma * e.depth_frozen_s);
    Result<slam::Factor> odo =
        slam::MakeOdometryXYH(k - 1, k, geometry::RelativeXYH(prev.dr_base, r.dr_base), psi);
    if (!odo.ok()) return odo.status();
    GLOSSY_RETURN_IF_ERROR(graph_.AddFactor(*odo));
    Result<slam::Factor> zpr = slam::MakeAbsoluteZPR(k, geometry::AbsoluteZPR(r.dr_base), phi);
    if (!zpr.ok()) return zpr.status();
    GLOSSY_RETURN_IF_ERROR(graph_.AddFactor(*zpr));
  }
  Result<slam::UpdateSummary> u = UpdateSolver();
  if (!u.ok()) {
    // The chain itself does not fit: the error ends the mission (capacity_exhausted).
    if (u.status().code() == ErrorCode::kCapacityExceeded) ++factor_blocks_refused_;
    return u.status();
  }
  e.chi2 = u->chi2;
  return Status::Ok();
}

Result<slam::UpdateSummary> Pipeline::UpdateSolver() {
  slam::IncrementalOptions inc;
  inc.compute_chi2 = true;
  Result<slam::UpdateSummary> u = solver_.Update(graph_, inc);
  if (!u.ok() && u.status().code() == ErrorCode::kCapacityExceeded) {
    // Between batch steps new variables go at the end of the old elimination order, which
    // fills more than a fresh one: the update after a failed one is a batch step (a new
    // ordering), which may hold the factor.
    u = solver_.Update(graph_, inc);
  }
  if (u.ok()) factor_blocks_used_ = solver_.factor().num_blocks();
  return u;
}

Status Pipeline::CloseLoops(const SubmapRecord& r, SubmapEvent& e) {
  GLOSSY_RETURN_IF_ERROR(loops_.AddSubmap(r.index, clouds_[r.index]));
  if (!options_.loop_closures) return Status::Ok();
  // The attempts are held until the solver has taken the accepted ones: one it cannot hold is
  // refused after all, and the events and the policy must hear that, not "accepted".
  const std::size_t factors_before = graph_.num_factors();
  std::size_t attempts = 0;
  Result<std::size_t> added =
      loops_.Close(r.index, std::span<const SubmapCloud>(clouds_).first(r.index + 1), graph_,
                   solver_, [&](const LoopAttempt& a) {
                     if (attempts < attempts_.size()) attempts_[attempts++] = a;
                   });
  Status status = added.status();
  if (added.ok() && *added > 0) {
    Result<slam::UpdateSummary> u = UpdateSolver();
    if (!u.ok() && u.status().code() == ErrorCode::kCapacityExceeded) {
      // The rule of a full Cholesky factor (capacities.max_factor_blocks): the closures' fill
      // does not fit, so they are refused (capacity) and the graph is as before them; the
      // solver starts afresh. If even that does not fit, the error ends the mission.
      graph_.TruncateFactors(factors_before);
      loops_.RefuseAccepted(*added);
      for (std::size_t i = 0; i < attempts; ++i) {
        if (!attempts_[i].accepted) continue;
        attempts_[i].accepted = false;
        attempts_[i].reason = LoopRejection::kCapacity;
      }
      factor_blocks_refused_ += *added;
      u = UpdateSolver();
    }
    if (u.ok()) {
      e.chi2 = u->chi2;
    } else {
      status = u.status();
    }
  }
  // Every attempt is told, also when an error ends the mission here.
  for (std::size_t i = 0; i < attempts; ++i) {
    const LoopAttempt& a = attempts_[i];
    ++e.loop_attempts;
    last_attempt_ = a;
    has_last_attempt_ = true;
    if (a.accepted) {
      ++e.loop_accepted;
      policy_.OnLoopClosure(a.candidate);
    }
    if (sink_ != nullptr) sink_->OnLoopAttempt(a);
  }
  return status;
}

void Pipeline::FuseMap(SubmapEvent& e) {
  batch_.Clear();
  const std::uint32_t n = e.index + 1;  // the submaps processed, this one included
  for (std::uint32_t i = 0; i < n; ++i) {
    (void)batch_.PushBack(
        mapping::SubmapAt{i, &maps_[i], graph_.value(i) * records_[i].map_in_base});
  }
  e.moved_or_new =
      map_.FuseAll(batch_.span(), options_.refusion_tolerance_m, options_.refusion_tolerance_rad);
  if (options_.initial_free_space_submaps > 0 && n >= options_.initial_free_space_submaps) {
    map_.ReleaseInitialFreeSpace();
  }
  cc_->Update(map_);
  e.map = map_.Counts();
}

Result<BackEndResult> Pipeline::Start() {
  if (!initialized_ || !start_ready_.load(std::memory_order_acquire)) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "pipeline: Start needs dead reckoning (attitude, depth and DVL)");
  }
  started_.store(true, std::memory_order_release);
  const auto t0 = Clock::now();
  Result<BackEndResult> r = Decide(start_stamp_us_, start_dr_, Backlog());
  timing_[static_cast<std::size_t>(Stage::kPolicy)].Add(MsSince(t0));
  return r;
}

Result<BackEndResult> Pipeline::RunBackEnd() {
  if (Failed()) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "pipeline: the back end failed before; no further submap is processed");
  }
  if (Backlog() == 0) {
    return Status::Error(ErrorCode::kFailedPrecondition, "pipeline: no closed submap to process");
  }
  Result<BackEndResult> r = RunStages();
  // A stage that failed leaves the submap half processed (its record without a pose, or a
  // pose without its map): the pipeline stops taking submaps rather than mis-index them.
  if (!r.ok()) failed_.store(true, std::memory_order_release);
  processed_.fetch_add(1, std::memory_order_acq_rel);
  return r;
}

alloc::ResourceStats Pipeline::SubmapQueue() const noexcept {
  return {options_.submap_queue_depth, Backlog(), backlog_high_water_, submaps_refused_};
}

Result<BackEndResult> Pipeline::RunStages() {
  SubmapRecord& r = records_[Processed()];
  SubmapEvent e;
  e.index = r.index;
  e.base_stamp_us = r.base_stamp_us;
  e.points = static_cast<std::uint32_t>(r.points.size());

  auto t = Clock::now();
  std::size_t words = 0;
  Describe(r, words_, words);
  e.keypoints = r.keypoints;
  e.descriptors = r.descriptors;
  e.words = r.words;
  timing_[static_cast<std::size_t>(Stage::kFeatures)].Add(MsSince(t));

  t = Clock::now();
  Result<std::uint32_t> added =
      index_.AddSubmap(std::span<const std::uint32_t>(words_.data(), words));
  if (!added.ok()) return added.status();
  e.glossy_score = index_.Score(r.index);
  e.s_g_min = 1.0;
  e.s_g_max = 0.0;
  for (std::uint32_t i = 0; i < index_.size(); ++i) {
    const double sg = index_.Score(i);
    e.s_g_min = std::min(e.s_g_min, sg);
    e.s_g_max = std::max(e.s_g_max, sg);
  }
  timing_[static_cast<std::size_t>(Stage::kSaliency)].Add(MsSince(t));

  t = Clock::now();
  GLOSSY_RETURN_IF_ERROR(UpdateGraph(r, e));
  double graph_ms = MsSince(t);

  t = Clock::now();
  GLOSSY_RETURN_IF_ERROR(CloseLoops(r, e));
  factor_blocks_high_water_ = std::max(factor_blocks_high_water_, factor_blocks_used_);
  timing_[static_cast<std::size_t>(Stage::kLoopClosures)].Add(MsSince(t));

  // Σ_r of the newest pose (Eq. 4) and U_r (Eq. 5).
  t = Clock::now();
  Result<slam::Mat6> p = solver_.Marginal(r.index);
  if (!p.ok()) return p.status();
  sigma_r_tangent_ = *p;
  sigma_r_ = slam::WorldXYHCovariance(graph_.value(r.index), *p);
  d_opt_ = slam::DOptimality(sigma_r_);
  u_r_ = slam::UncertaintyRatio(sigma_r_, options_.policy.allowed_d_opt);
  bases_.Clear();
  for (std::uint32_t i = 0; i <= r.index; ++i) (void)bases_.PushBack(graph_.value(i));
  // The sweep in the base frame: the first scan's pose, and the closing scan's from dead
  // reckoning (exact within a submap up to its drift).
  if (sweeps_.size() <= r.index) (void)sweeps_.Resize(r.index + 1);  // max_submaps, as bases_
  sweeps_[r.index] = policy::Sweep{r.map_in_base, r.dr_base.Inverse() * r.dr_close};
  correction_ = graph_.value(r.index) * r.dr_base.Inverse();
  graph_ms += MsSince(t);
  timing_[static_cast<std::size_t>(Stage::kPoseGraph)].Add(graph_ms);
  e.d_opt = d_opt_;
  e.u_r = u_r_;
  e.sigma_r = sigma_r_;
  e.estimate = graph_.value(r.index);

  t = Clock::now();
  FuseMap(e);
  timing_[static_cast<std::size_t>(Stage::kMap)].Add(MsSince(t));
  if (sink_ != nullptr) sink_->OnSubmap(e);

  t = Clock::now();
  // Closed submaps already waiting behind this one (it is counted in the backlog until done).
  const std::uint32_t backlog = Backlog();
  Result<BackEndResult> out = Decide(r.close_stamp_us, r.dr_close, backlog > 0 ? backlog - 1 : 0);
  timing_[static_cast<std::size_t>(Stage::kPolicy)].Add(MsSince(t));
  return out;
}

Result<BackEndResult> Pipeline::Decide(std::int64_t stamp_us, const geometry::Pose3& dr_now,
                                       std::uint32_t behind) {
  policy::DecisionInputs in;
  // The submaps processed so far (Start: none; RunStages: up to the one it works on).
  in.submaps = static_cast<std::uint32_t>(bases_.size());
  const geometry::Pose3 now = correction_ * dr_now;
  in.current = ToPlan(now);
  in.u_r = u_r_;
  in.bases = bases_.span();
  in.sweeps = sweeps_.span().first(std::min(sweeps_.size(), bases_.size()));
  in.index = &index_;
  in.behind = behind;
  if (in.submaps > 0) {
    const std::uint32_t k = in.submaps - 1;
    in.x_r = graph_.value(k);
    in.sigma_r = sigma_r_tangent_;  // the marginal RunStages computed after the last update
  } else {
    in.x_r = now;
  }
  Result<const policy::Decision*> d = policy_.Decide(in, planner_, *cc_);
  if (!d.ok()) return d.status();
  const policy::Decision& decision = **d;
  if (sink_ != nullptr) sink_->OnDecision(decision);
  last_action_ = decision.action;
  BackEndResult out;
  out.action = decision.action;
  if ((decision.action == policy::Action::kExplore ||
       decision.action == policy::Action::kRevisit) &&
      decision.path.size() > 1) {
    // Waypoints are world positions (hal::Waypoint): the estimated world frame the planner
    // planned in. A vehicle whose own controller steers by its navigation (dead reckoning)
    // needs them in that frame instead: correction_.Inverse() maps them there (issue 13's
    // DDS vehicle adapter); the simulator steers its true position, so it takes them as they are.
    hal::Trajectory& t = out.command;
    t.stamp_us = stamp_us;
    t.id = ++trajectory_id_;
    t.count = 0;
    for (std::size_t i = 1; i < decision.path.size() && t.count < hal::kMaxWaypoints; ++i) {
      const geometry::Pose3 x = FromPlan(decision.path[i]);
      hal::Waypoint& w = t.waypoints[t.count++];
      w.x_m = x.t.x();
      w.y_m = x.t.y();
      w.z_m = x.t.z();
      w.yaw_rad = geometry::WorldXYH(x)[2];
      w.speed_mps = options_.nbv.speed_mps;
    }
    out.send = true;
  }
  return out;
}

namespace {

status::BasePose ToBasePose(const geometry::Pose3& x) {
  const geometry::Vec3 xyh = geometry::WorldXYH(x);
  return {xyh[0], xyh[1], x.t.z(), xyh[2]};
}

status::Mode ModeOf(policy::Action a) {
  switch (a) {
    case policy::Action::kExplore:
      return status::Mode::kExplore;
    case policy::Action::kRevisit:
      return status::Mode::kRevisit;
    case policy::Action::kHold:
      return status::Mode::kHold;
    case policy::Action::kComplete:
      return status::Mode::kDone;
  }
  return status::Mode::kExplore;
}

}  // namespace

void Pipeline::FillHistory(status::History& h) const noexcept {
  h.d_sigma_allow = options_.policy.allowed_d_opt;
  h.stage_count = static_cast<std::uint32_t>(std::min(kStageCount, h.stage_names.size()));
  for (std::size_t i = 0; i < h.stage_count; ++i)
    h.stage_names[i].Set(StageName(static_cast<Stage>(i)));
  const policy::Decision& d = policy_.Last();
  const std::uint64_t accepted = loops_.Stats().accepted;
  while (h.count + h.not_kept < Estimated()) {
    if (h.count >= h.submaps.size()) {
      ++h.not_kept;
      continue;
    }
    status::SubmapPoint& p = h.submaps[h.count];
    p = status::SubmapPoint{};
    p.submap = static_cast<std::uint32_t>(h.count + h.not_kept);
    // Mission time when the submap closed (first_stamp_us_ is set before the first close).
    p.elapsed_s = static_cast<double>(records_[p.submap].close_stamp_us - first_stamp_us_) * 1e-6;
    p.u_r = u_r_;
    p.d_sigma_r = d_opt_;
    const std::uint64_t before = h.count > 0 ? h.submaps[h.count - 1].loop_closures_total : 0;
    p.loop_closures_total = accepted;
    p.loop_closures = static_cast<std::uint32_t>(accepted - std::min(before, accepted));
    p.mode = ModeOf(last_action_);
    if (d.action == policy::Action::kRevisit && d.chosen >= 0)
      p.revisit_target =
          static_cast<std::int32_t>(d.candidates[static_cast<std::size_t>(d.chosen)].submap);
    p.observed_fraction = map_.Counts().ObservedFraction();
    for (std::size_t i = 0; i < h.stage_count; ++i) {
      p.stage_ms[i] = timing_[i].last_ms;
      p.back_end_ms += timing_[i].last_ms;
    }
    p.dead_reckoned = ToBasePose(records_[p.submap].dr_base);
    ++h.count;
  }
  const std::uint32_t kept = std::min<std::uint32_t>(h.count, Estimated());
  for (std::uint32_t i = 0; i < kept; ++i) h.submaps[i].estimated = ToBasePose(graph_.value(i));
}

void Pipeline::RecordHeapUse(alloc::MemoryPlan& plan) const noexcept {
  plan.RecordHeapUse("map.octree", map_.OctreeBytes());
  plan.RecordHeapUse("map.octomap_keys", mapping::GlobalMap::FixedHeapBytes());
  if (vocabulary_ != nullptr) {
    plan.RecordHeapUse("saliency.vocabulary", VocabularyBytes(vocabulary_->size()).value());
  }
}

void Pipeline::FillTopView(status::TopView& v) const noexcept {
  const mapping::GlobalMapOptions& o = map_.Options();
  const double extent_x = o.volume_max_m.x() - o.volume_min_m.x();
  const double extent_y = o.volume_max_m.y() - o.volume_min_m.y();
  const double max_cells = static_cast<double>(status::TopView::kMaxCells);
  v.cell_m = std::max({o.resolution_m, extent_x / max_cells, extent_y / max_cells});
  v.min_x_m = o.volume_min_m.x();
  v.min_y_m = o.volume_min_m.y();
  v.nx = static_cast<std::uint32_t>(std::clamp(std::ceil(extent_x / v.cell_m), 0.0, max_cells));
  v.ny = static_cast<std::uint32_t>(std::clamp(std::ceil(extent_y / v.cell_m), 0.0, max_cells));
  v.submaps = Submaps();
  std::fill(v.occupied.begin(), v.occupied.end(), std::uint8_t{0});
  if (v.nx == 0 || v.ny == 0) return;
  for (std::size_t i = 0; i < map_.Size(); ++i) {
    if (map_.Observed(i) != mapping::Occupancy::kOccupied) continue;
    const Eigen::Vector3d c = map_.Center(i);
    const auto ix = static_cast<std::int64_t>(std::floor((c.x() - v.min_x_m) / v.cell_m));
    const auto iy = static_cast<std::int64_t>(std::floor((c.y() - v.min_y_m) / v.cell_m));
    if (ix < 0 || iy < 0 || ix >= v.nx || iy >= v.ny) continue;
    std::uint8_t& cell =
        v.occupied[static_cast<std::size_t>(iy) * v.nx + static_cast<std::size_t>(ix)];
    if (cell < 255) ++cell;
  }
}

void Pipeline::FillProgress(status::Snapshot& s) const noexcept {
  s.mission.submaps = Submaps();
  s.mission.scans = scans_;
  s.mission.elapsed_s =
      first_stamp_us_ < 0 ? 0.0 : static_cast<double>(last_stamp_us_ - first_stamp_us_) * 1e-6;
}

std::uint32_t Pipeline::FillCapacities(std::span<status::Capacity> out) const noexcept {
  std::uint32_t count = 0;
  auto add = [&](std::string_view name, std::string_view rule, const alloc::ResourceStats& st) {
    GLOSSY_ASSERT(rule.size() <= status::Name::kCapacity, "capacity rule '%.*s' is cut",
                  static_cast<int>(rule.size()), rule.data());
    if (count >= out.size()) return;
    status::Capacity& c = out[count++];
    c.name.Set(name);
    c.rule.Set(rule);
    c.stats = st;
  };
  const std::uint32_t n = processed_.load(std::memory_order_relaxed);
  add("submaps", "mission.submaps may not exceed it", {options_.max_submaps, n, n, 0});
  add("factors", "further loop closures refused", graph_.FactorStats());
  const LoopClosureStats& loops = loops_.Stats();
  add("loop_closures", "further loop closures refused",
      {options_.loop_closure.max_loop_closures, loops.accepted, loops.accepted,
       loops.by_reason[static_cast<std::size_t>(LoopRejection::kCapacity)]});
  add("factor_blocks", "closures refused; else the mission ends",
      {options_.max_factor_blocks, factor_blocks_used_, factor_blocks_high_water_,
       factor_blocks_refused_});
  const alloc::ResourceStats k = bundle_.keypoints().Stats();
  add("keypoints_per_submap", "the strongest kept",
      {k.capacity, n > 0 ? records_[n - 1].keypoints : 0, k.high_water, k.overflows});
  // Not listed: a submap map's observations, sized from capacities.scans_per_submap (a scan
  // and a vehicle box per scan), cannot overflow; the global map's OctoMap is bounded by
  // map.volume (its heap bound in the memory lines).
  return count;
}

void Pipeline::FillSnapshot(status::Snapshot& s) const noexcept {
  s.mission.method.Set(config::PolicyMethodName(options_.policy.method));
  s.mission.mode = ModeOf(last_action_);
  const bool started = started_.load(std::memory_order_relaxed);
  if (!started) s.mission.mode = status::Mode::kStarting;
  s.uncertainty.d_sigma_r = d_opt_;
  s.uncertainty.d_sigma_allow = options_.policy.allowed_d_opt;
  s.uncertainty.u_r = u_r_;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      s.uncertainty.sigma_r_xyh[static_cast<std::size_t>(3 * i + j)] = sigma_r_(i, j);
  const policy::Decision& d = policy_.Last();
  s.decision.made = started;
  s.decision.at_submap = d.at_submap;
  s.decision.count = static_cast<std::uint32_t>(
      std::min<std::size_t>(d.candidate_count, status::RevisitDecision::kMaxCandidates));
  for (std::uint32_t i = 0; i < s.decision.count; ++i) {
    const policy::CandidateTerms& c = d.candidates[i];
    status::RevisitCandidate& o = s.decision.candidates[i];
    o.submap_id = c.submap;
    o.glossy_score = c.glossy_score;
    o.u_k = c.u_k;
    o.gain_k = c.gain_k;
    o.p_k = c.p_k;
    o.path_length_m = c.path_length_m;
    o.chosen = c.chosen;
  }
  s.decision.none_reason.Set(d.chosen >= 0 ? std::string_view() : d.reason);
  const LoopClosureStats& loops = loops_.Stats();
  s.loop_closures.attempted = loops.attempted;
  s.loop_closures.accepted = loops.accepted;
  s.loop_closures.reason_count = 0;
  for (int k = 1;
       k < kLoopRejectionCount && s.loop_closures.reason_count < status::LoopClosures::kMaxReasons;
       ++k) {
    status::NamedCount& n = s.loop_closures.rejected[s.loop_closures.reason_count++];
    n.name.Set(LoopRejectionName(static_cast<LoopRejection>(k)));
    n.count = loops.by_reason[static_cast<std::size_t>(k)];
  }
  s.capacity_count = FillCapacities(s.capacities);
  s.loop_closures.has_last = has_last_attempt_;
  if (has_last_attempt_) {
    auto& l = s.loop_closures.last;
    l.from_submap = last_attempt_.query;
    l.to_submap = last_attempt_.candidate;
    l.accepted = last_attempt_.accepted;
    l.reason.Set(last_attempt_.accepted ? std::string_view()
                                        : LoopRejectionName(last_attempt_.reason));
    l.rmse_m = last_attempt_.rmse_m;
    l.inlier_ratio = last_attempt_.inlier_ratio;
    l.degeneracy = last_attempt_.degeneracy;
    l.chi2 = last_attempt_.consistency_chi2;
    l.iterations = static_cast<std::uint32_t>(last_attempt_.iterations);
  }
  const mapping::MapCounts& m = map_.Counts();
  s.map.known_voxels = m.known;
  s.map.occupied_voxels = m.occupied;
  s.map.free_voxels = m.free;
  s.map.observed_fraction = m.ObservedFraction();
  s.stage_count = 0;
  for (std::size_t i = 0; i < kStageCount && s.stage_count < status::Snapshot::kMaxStages; ++i) {
    status::StageTiming& st = s.stages[s.stage_count++];
    st.name.Set(kStageNames[i]);
    st.last_ms = timing_[i].last_ms;
    st.mean_ms = timing_[i].mean_ms;
    st.max_ms = timing_[i].max_ms;
    st.runs = timing_[i].runs;
  }
}

}  // namespace glossy::mission
