// SPDX-License-Identifier: MIT
#include "mission/loop_closure.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "alloc/checked_size.hpp"
#include "geometry/projections.hpp"

namespace glossy::mission {

using geometry::Mat36;
using geometry::Pose3;
using slam::Mat3;
using slam::Mat6;
using slam::Vec3;

namespace {

// Cell keys: 11 bits for x and y, 10 for z, each the cell index offset by half its range.
constexpr int kBitsXY = 11;
constexpr int kBitsZ = 10;
constexpr std::int64_t kHalfXY = std::int64_t{1} << (kBitsXY - 1);
constexpr std::int64_t kHalfZ = std::int64_t{1} << (kBitsZ - 1);

// The key of the cell holding `p` (cells of 1 / inv_cell metres); false outside the key range.
bool CellKey(double x, double y, double z, double inv_cell, std::uint32_t* key) {
  const double fx = std::floor(x * inv_cell), fy = std::floor(y * inv_cell),
               fz = std::floor(z * inv_cell);
  // Written so that NaN fails too.
  if (!(fx >= -kHalfXY && fx < kHalfXY && fy >= -kHalfXY && fy < kHalfXY && fz >= -kHalfZ &&
        fz < kHalfZ)) {
    return false;
  }
  const auto ix = static_cast<std::uint32_t>(static_cast<std::int64_t>(fx) + kHalfXY);
  const auto iy = static_cast<std::uint32_t>(static_cast<std::int64_t>(fy) + kHalfXY);
  const auto iz = static_cast<std::uint32_t>(static_cast<std::int64_t>(fz) + kHalfZ);
  *key = (ix << (kBitsXY + kBitsZ)) | (iy << kBitsZ) | iz;
  return true;
}

// Bytes of an arena array of `n` T with the worst-case padding to its alignment.
template <class T>
alloc::CheckedSize ArrayBytes(std::size_t n) {
  return alloc::CheckedSize(n) * alloc::CheckedSize(sizeof(T)) + alloc::CheckedSize(alignof(T) - 1);
}

Pose3 ToPose(const registration::Mat4& T) {
  return {geometry::ProjectToSO3(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>()};
}

registration::Mat4 ToMatrix(const Pose3& p) {
  registration::Mat4 T = registration::Mat4::Identity();
  T.topLeftCorner<3, 3>() = p.R;
  T.topRightCorner<3, 1>() = p.t;
  return T;
}

// Γ's variance along the motion a partial match held (m² or rad² of [δt; δθ]): no information.
constexpr double kHeldVariance = 1e2;

// Γ never tighter than diag(floor) in any direction: the covariance whitened by the floor has
// its eigenvalues raised to at least 1 (so Γ ⪰ diag(floor), in particular Γ_ii ≥ floor_i, and
// Γ is unchanged wherever ICP's own uncertainty is already larger than the floor).
Mat3 FloorCovariance(const Mat3& gamma, const Vec3& floor) {
  const Vec3 s = floor.cwiseSqrt();
  const Mat3 W = s.cwiseInverse().asDiagonal();
  const Mat3 white = W * gamma * W;
  Eigen::SelfAdjointEigenSolver<Mat3> eig(0.5 * (white + white.transpose()));
  const Vec3 lambda = eig.eigenvalues().cwiseMax(1.0);
  const Mat3 raised = eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
  const Mat3 out = s.asDiagonal() * raised * s.asDiagonal();
  return 0.5 * (out + out.transpose());
}

// An LDLT that factored a positive definite matrix (every pivot > 0).
template <class Ldlt>
bool PositiveDefinite(const Ldlt& ldlt) {
  return ldlt.info() == Eigen::Success && ldlt.isPositive() && (ldlt.vectorD().array() > 0).all();
}

double XyhDegeneracy(const registration::IcpResult& r) {
  // x, y and the rotation about z of [δt; δθ], the rotation as the arc at the target's radius.
  constexpr int kXyh[3] = {0, 1, 5};
  const double arm = r.radius > 0 ? r.radius : 1.0;
  Mat3 H;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      H(i, j) =
          r.degeneracy_hessian(kXyh[i], kXyh[j]) / ((i == 2 ? arm : 1.0) * (j == 2 ? arm : 1.0));
    }
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(H, Eigen::EigenvaluesOnly);
  const Vec3 l = eig.eigenvalues();
  return l[2] > 0 ? l[0] / l[2] : 0.0;
}

}  // namespace

std::string_view LoopRejectionName(LoopRejection r) noexcept {
  switch (r) {
    case LoopRejection::kNone:
      return "accepted";
    case LoopRejection::kOverlap:
      return "overlap";
    case LoopRejection::kMahalanobis:
      return "mahalanobis";
    case LoopRejection::kNotConverged:
      return "not_converged";
    case LoopRejection::kDegenerate:
      return "degenerate";
    case LoopRejection::kFewInliers:
      return "few_inliers";
    case LoopRejection::kRmse:
      return "rmse";
    case LoopRejection::kInconsistent:
      return "inconsistent";
    case LoopRejection::kCapacity:
      return "capacity";
  }
  return "unknown";
}

void LoopCloser::RefuseAccepted(std::size_t n) noexcept {
  if (n > stats_.accepted) n = static_cast<std::size_t>(stats_.accepted);
  stats_.accepted -= n;
  stats_.by_reason[static_cast<std::size_t>(LoopRejection::kNone)] -= n;
  stats_.by_reason[static_cast<std::size_t>(LoopRejection::kCapacity)] += n;
}

LoopClosureOptions LoopClosureOptionsFromConfig(const config::Config& c) {
  const config::LoopClosureConfig& l = c.loop_closure;
  LoopClosureOptions o;
  o.max_candidates = static_cast<std::size_t>(l.max_candidates);
  o.min_predicted_overlap = l.min_predicted_overlap;
  o.mahalanobis_gate = l.mahalanobis_gate;
  o.icp.method = registration::IcpOptions::Method::kPointToPlane;
  o.icp.max_correspondence_m = static_cast<float>(l.icp_max_correspondence_m);
  o.icp.max_iterations = static_cast<int>(l.icp_max_iterations);
  o.icp.degeneracy_ratio = l.degeneracy_ratio;
  // A closure measures x, y and heading; depth, roll and pitch have absolute factors. ICP holds
  // them at the graph's prediction (Attempt sets the vertical), so that a match of walls
  // without the floor is not refused as degenerate in depth.
  o.icp.solve_xyh = true;
  o.icp.hold_weak = l.partial_closures;
  o.min_inliers = static_cast<std::size_t>(l.min_inliers);
  o.min_inlier_ratio = l.min_inlier_ratio;
  o.max_rmse_m = l.max_rmse_m;
  o.consistency_gate = l.consistency_gate;
  o.covariance_floor_xyh =
      Vec3(l.covariance_floor_xyh[0], l.covariance_floor_xyh[1], l.covariance_floor_xyh[2]);
  o.normal_radius_m = static_cast<float>(c.loop_closure.normal_radius_m);
  const config::Vec3& psi = c.slam.odometry_xyh_variance;
  o.drift_xyh = l.drift_scale * Vec3(psi[0], psi[1], psi[2]);
  o.max_loop_closures = static_cast<std::size_t>(c.capacities.max_loop_closures);
  return o;
}

std::size_t LoopCloser::RequiredBytes(const LoopClosureOptions& /*o*/, std::size_t max_points,
                                      std::size_t max_submaps) noexcept {
  const alloc::CheckedSize bytes =
      alloc::CheckedSize(features::CloudBundle::RequiredBytes(max_points, 0)) +
      ArrayBytes<Scored>(max_submaps) +
      ArrayBytes<std::uint32_t>(
          (alloc::CheckedSize(max_points) * alloc::CheckedSize(max_submaps)).value()) +
      ArrayBytes<std::uint32_t>(max_submaps) + ArrayBytes<std::uint64_t>(max_points) +
      ArrayBytes<QueryCell>(max_points);
  return bytes.value();
}

Status LoopCloser::Init(alloc::Arena& arena, const LoopClosureOptions& o, std::size_t max_points,
                        std::size_t max_submaps) {
  if (initialized_) {
    return Status::Error(ErrorCode::kFailedPrecondition, "loop closure: Init called twice");
  }
  if (max_points == 0 || max_points > UINT32_MAX || max_submaps == 0 || max_submaps > UINT32_MAX) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: %zu points per submap, %zu submaps", max_points,
                         max_submaps);
  }
  GLOSSY_RETURN_IF_ERROR(registration::Validate(o.icp));
  if (o.icp.method != registration::IcpOptions::Method::kPointToPlane) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: icp.method must be point-to-plane");
  }
  GLOSSY_RETURN_IF_ERROR(features::CheckRadius(o.normal_radius_m, "loop closure normal radius"));
  if (!(o.overlap_cell_m > 1e-3 && o.overlap_cell_m <= 100)) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: overlap_cell_m must be in (0.001, 100] m, not %g",
                         o.overlap_cell_m);
  }
  if (!(o.min_predicted_overlap >= 0 && o.min_predicted_overlap <= 1) ||
      !(o.min_inlier_ratio >= 0 && o.min_inlier_ratio <= 1)) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: min_predicted_overlap %g and min_inlier_ratio %g must "
                         "be in [0, 1]",
                         o.min_predicted_overlap, o.min_inlier_ratio);
  }
  if (!(o.mahalanobis_gate >= 0) || !(o.consistency_gate >= 0) || !(o.max_rmse_m > 0) ||
      !std::isfinite(o.mahalanobis_gate) || !std::isfinite(o.consistency_gate) ||
      !std::isfinite(o.max_rmse_m)) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: gates %g, %g and max_rmse_m %g must be finite, "
                         "non-negative (max_rmse_m positive)",
                         o.mahalanobis_gate, o.consistency_gate, o.max_rmse_m);
  }
  for (int i = 0; i < 3; ++i) {
    if (!(o.drift_xyh[i] >= 0) || !std::isfinite(o.drift_xyh[i])) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "loop closure: drift_xyh[%d] must be finite and not negative, not %g", i,
                           o.drift_xyh[i]);
    }
    if (!(o.covariance_floor_xyh[i] > 0) || !std::isfinite(o.covariance_floor_xyh[i])) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "loop closure: covariance_floor_xyh[%d] must be positive, not %g", i,
                           o.covariance_floor_xyh[i]);
    }
  }
  const alloc::CheckedSize slots = alloc::CheckedSize(max_points) * alloc::CheckedSize(max_submaps);
  if (slots.overflowed()) {
    return Status::Error(ErrorCode::kOutOfMemory, "loop closure: %zu × %zu cells overflow",
                         max_points, max_submaps);
  }
  GLOSSY_RETURN_IF_ERROR(target_.Init(arena, max_points, 0));
  GLOSSY_RETURN_IF_ERROR(candidates_.Init(arena, max_submaps));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(cells_, slots.value()));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(cell_count_, max_submaps));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(sort_scratch_, max_points));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(query_cells_, max_points));
  options_ = o;
  cells_per_submap_ = max_points;
  max_points_ = max_points;
  max_submaps_ = max_submaps;
  num_added_ = 0;
  initialized_ = true;
  return Status::Ok();
}

Status LoopCloser::AddSubmap(std::uint32_t index, const SubmapCloud& cloud) {
  if (!initialized_) {
    return Status::Error(ErrorCode::kFailedPrecondition, "loop closure: not initialised");
  }
  if (index != num_added_) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: submap %u added, expected submap %u (in order)", index,
                         num_added_);
  }
  if (index >= max_submaps_) {
    return Status::Error(ErrorCode::kCapacityExceeded, "loop closure: submap %u, room for %zu",
                         index, max_submaps_);
  }
  if (cloud.points.size() > max_points_) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "loop closure: submap %u has %zu points, room for %zu", index,
                         cloud.points.size(), max_points_);
  }
  const std::span<std::uint32_t> slot =
      cells_.subspan(static_cast<std::size_t>(index) * cells_per_submap_, cells_per_submap_);
  const double inv_cell = 1.0 / options_.overlap_cell_m;
  std::size_t n = 0;
  for (const Eigen::Vector3f& p : cloud.points) {
    std::uint32_t key;
    if (CellKey(p.x(), p.y(), p.z(), inv_cell, &key)) slot[n++] = key;
  }
  std::sort(slot.begin(), slot.begin() + static_cast<std::ptrdiff_t>(n));
  const auto last = std::unique(slot.begin(), slot.begin() + static_cast<std::ptrdiff_t>(n));
  cell_count_[index] = static_cast<std::uint32_t>(last - slot.begin());
  ++num_added_;
  return Status::Ok();
}

Status LoopCloser::BuildQueryCells(std::span<const Eigen::Vector3f> points) {
  if (points.size() > max_points_) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "loop closure: query has %zu points, room for %zu", points.size(),
                         max_points_);
  }
  const double inv_cell = 1.0 / options_.overlap_cell_m;
  std::size_t n = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint32_t key;
    if (CellKey(points[i].x(), points[i].y(), points[i].z(), inv_cell, &key)) {
      sort_scratch_[n++] = (std::uint64_t{key} << 32) | i;
    }
  }
  std::sort(sort_scratch_.begin(), sort_scratch_.begin() + static_cast<std::ptrdiff_t>(n));
  num_query_cells_ = 0;
  for (std::size_t i = 0; i < n;) {
    const auto key = static_cast<std::uint32_t>(sort_scratch_[i] >> 32);
    QueryCell cell;
    cell.key = key;
    double sx = 0, sy = 0, sz = 0;
    for (; i < n && static_cast<std::uint32_t>(sort_scratch_[i] >> 32) == key; ++i) {
      const Eigen::Vector3f& p = points[sort_scratch_[i] & 0xffffffffu];
      sx += static_cast<double>(p.x());
      sy += static_cast<double>(p.y());
      sz += static_cast<double>(p.z());
      ++cell.count;
    }
    cell.x = sx / cell.count;
    cell.y = sy / cell.count;
    cell.z = sz / cell.count;
    query_cells_[num_query_cells_++] = cell;
  }
  return Status::Ok();
}

double LoopCloser::Overlap(std::uint32_t c, const Pose3& T_cq) const {
  if (num_query_cells_ == 0) return 0.0;
  const auto begin = cells_.begin() + static_cast<std::ptrdiff_t>(c * cells_per_submap_);
  const auto end = begin + cell_count_[c];
  const double inv_cell = 1.0 / options_.overlap_cell_m;
  std::size_t hits = 0;
  for (std::size_t i = 0; i < num_query_cells_; ++i) {
    const QueryCell& q = query_cells_[i];
    const Vec3 p = T_cq.Transform(Vec3(q.x, q.y, q.z));
    std::uint32_t key;
    if (CellKey(p.x(), p.y(), p.z(), inv_cell, &key) && std::binary_search(begin, end, key)) {
      ++hits;
    }
  }
  return static_cast<double>(hits) / static_cast<double>(num_query_cells_);
}

Status LoopCloser::PredictedCovariance(std::uint32_t c, std::uint32_t q,
                                       const slam::PoseGraph& graph, slam::PoseGraphSolver& solver,
                                       Vec3* predicted, Mat3* covariance) {
  Mat36 J_c, J_q;
  *predicted = geometry::RelativeXYH(graph.value(c), graph.value(q), &J_c, &J_q);
  const bool fixed_c = graph.fixed(c), fixed_q = graph.fixed(q);
  if (!fixed_c && !fixed_q) {
    Result<Eigen::Matrix<double, 12, 12>> joint = solver.JointMarginal(c, q);
    if (!joint.ok()) return joint.status();
    Eigen::Matrix<double, 3, 12> J;
    J.leftCols<6>() = J_c;
    J.rightCols<6>() = J_q;
    *covariance = J * (*joint) * J.transpose();
  } else if (fixed_c != fixed_q) {
    // A fixed variable has no uncertainty: only the other one's marginal contributes.
    Result<Mat6> m = solver.Marginal(fixed_c ? q : c);
    if (!m.ok()) return m.status();
    const Mat36& J = fixed_c ? J_q : J_c;
    *covariance = J * (*m) * J.transpose();
  } else {
    covariance->setZero();
  }
  *covariance = 0.5 * (*covariance + covariance->transpose()).eval();
  return Status::Ok();
}

void LoopCloser::PrepareGate(std::span<const Eigen::Vector3f> points, const Pose3& x_q) {
  // Horizontal offsets o of the query's points from its base, in the world's axes.
  double sx = 0, sy = 0, sq = 0;
  for (const Eigen::Vector3f& p : points) {
    const Vec3 o = x_q.R * p.cast<double>();
    sx += o.x();
    sy += o.y();
    sq += o.x() * o.x() + o.y() * o.y();
  }
  const double n = static_cast<double>(std::max<std::size_t>(points.size(), 1));
  gate_mean_x_ = sx / n;
  gate_mean_y_ = sy / n;
  gate_mean_sq_ = sq / n;
  gate_radius_sq_ =
      std::max(0.0, gate_mean_sq_ - gate_mean_x_ * gate_mean_x_ - gate_mean_y_ * gate_mean_y_);
}

double LoopCloser::GateStatistic(const Pose3& x_c, const Mat3& covariance) const {
  // An XYH error e of L(x_c, x_q) moves a query point at horizontal offset o from the query's
  // base (in c's heading frame) by (e_x, e_y) + e_h ẑ × o; its mean squared displacement over
  // the query's points is eᵀ M e with M = [I₂, J ō; (J ō)ᵀ, mean |o|²], J ō = (−ō_y, ō_x).
  const double yaw = geometry::ToEulerZYX(x_c.R).yaw_rad;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double ox = c * gate_mean_x_ + s * gate_mean_y_;
  const double oy = -s * gate_mean_x_ + c * gate_mean_y_;
  Mat3 M;
  M << 1, 0, -oy, 0, 1, ox, -oy, ox, gate_mean_sq_;
  // λ_max(Σ^½ M Σ^½): the largest mean squared displacement on the unit Mahalanobis sphere.
  Eigen::SelfAdjointEigenSolver<Mat3> eig_s(covariance);
  const Vec3 root = eig_s.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const Mat3 S = eig_s.eigenvectors() * root.asDiagonal() * eig_s.eigenvectors().transpose();
  const Mat3 B = S * M * S;
  Eigen::SelfAdjointEigenSolver<Mat3> eig_b(0.5 * (B + B.transpose()), Eigen::EigenvaluesOnly);
  const double lambda_max = eig_b.eigenvalues()[2];
  // The squared Mahalanobis distance of the smallest error that moves the query (RMS) by its
  // own horizontal radius ρ; unbounded for a (numerically) certain prediction.
  if (!(lambda_max > 0)) return kUnboundedGate;
  return std::min(gate_radius_sq_ / lambda_max, kUnboundedGate);
}

Status LoopCloser::Select(std::uint32_t query, std::span<const SubmapCloud> clouds,
                          const slam::PoseGraph& graph, slam::PoseGraphSolver& solver) {
  candidates_.Clear();
  if (!initialized_) {
    return Status::Error(ErrorCode::kFailedPrecondition, "loop closure: not initialised");
  }
  if (query >= graph.num_variables() || query >= clouds.size()) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop closure: query %u with %zu variables and %zu clouds", query,
                         graph.num_variables(), clouds.size());
  }
  if (query > num_added_ + 1) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "loop closure: closing submap %u with only %u submaps added (AddSubmap "
                         "every submap before closing a later one)",
                         query, num_added_);
  }
  GLOSSY_RETURN_IF_ERROR(BuildQueryCells(clouds[query].points));
  const Pose3& x_q = graph.value(query);
  PrepareGate(clouds[query].points, x_q);
  const std::uint32_t end = std::min(query > 0 ? query - 1 : 0u, num_added_);
  for (std::uint32_t c = 0; c < end; ++c) {
    ++stats_.candidates_considered;
    const Pose3& x_c = graph.value(c);
    Scored s;
    s.submap = c;
    s.overlap = Overlap(c, x_c.Inverse() * x_q);
    if (s.overlap < options_.min_predicted_overlap || s.overlap <= 0) {
      ++stats_.by_reason[static_cast<std::size_t>(LoopRejection::kOverlap)];
      continue;
    }
    GLOSSY_RETURN_IF_ERROR(
        PredictedCovariance(c, query, graph, solver, &s.predicted, &s.covariance));
    s.mahalanobis = GateStatistic(x_c, s.covariance);
    if (s.mahalanobis < options_.mahalanobis_gate) {
      ++stats_.by_reason[static_cast<std::size_t>(LoopRejection::kMahalanobis)];
      continue;
    }
    if (!candidates_.PushBack(s)) {
      return Status::Error(ErrorCode::kCapacityExceeded, "loop closure: %zu candidates",
                           candidates_.capacity());
    }
  }
  // Best predicted overlap first; ties to the older submap (deterministic).
  std::sort(candidates_.begin(), candidates_.end(), [](const Scored& a, const Scored& b) {
    return a.overlap != b.overlap ? a.overlap > b.overlap : a.submap < b.submap;
  });
  if (candidates_.size() > options_.max_candidates) {
    (void)candidates_.Resize(options_.max_candidates);
  }
  return Status::Ok();
}

void LoopCloser::OverlapTimes(const SubmapCloud& candidate, const SubmapCloud& query,
                              const Pose3& T_cq, float reach, LoopAttempt& a) const {
  a.drift_u_candidate = a.drift_u_query = 0;  // no term unless both clouds have scan times
  if (candidate.scan_ends.empty() || query.scan_ends.empty()) return;
  // |scan − anchor| / scans of the scan that holds point `i` (scan_ends ascending).
  const auto when = [](const SubmapCloud& s, std::uint32_t i) {
    const auto it = std::upper_bound(s.scan_ends.begin(), s.scan_ends.end(), i);
    const double scan = static_cast<double>(it - s.scan_ends.begin());
    return std::abs(scan - static_cast<double>(s.anchor_scan)) /
           static_cast<double>(s.scan_ends.size());
  };
  const Eigen::Matrix3f R = T_cq.R.cast<float>();
  const Eigen::Vector3f t = T_cq.t.cast<float>();
  const float reach_sq = reach * reach;
  double sum_c = 0, sum_q = 0;
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < query.points.size(); ++i) {
    std::uint32_t j = 0;
    float d2 = 0;
    if (!target_.tree().Nearest1(R * query.points[i] + t, &j, &d2, reach_sq)) continue;
    sum_q += when(query, i);
    sum_c += when(candidate, j);
    ++n;
  }
  if (n == 0) return;
  a.drift_u_candidate = sum_c / static_cast<double>(n);
  a.drift_u_query = sum_q / static_cast<double>(n);
}

Result<LoopAttempt> LoopCloser::Attempt(std::uint32_t query, const Scored& candidate,
                                        std::span<const SubmapCloud> clouds,
                                        slam::PoseGraph& graph) {
  const std::uint32_t c = candidate.submap;
  LoopAttempt a;
  a.query = query;
  a.candidate = c;
  a.predicted_overlap = candidate.overlap;
  a.mahalanobis = candidate.mahalanobis;
  a.predicted_xyh = candidate.predicted;
  ++stats_.attempted;

  const Pose3& x_c = graph.value(c);
  const Pose3 T_cq = x_c.Inverse() * graph.value(query);
  GLOSSY_RETURN_IF_ERROR(target_.SetPoints(clouds[c].points));
  GLOSSY_RETURN_IF_ERROR(target_.ComputeNormals(options_.normal_radius_m, clouds[c].viewpoint));
  const std::span<const Eigen::Vector3f> source = clouds[query].points;
  registration::IcpOptions icp_options = options_.icp;
  icp_options.up = x_c.R.transpose() * Vec3::UnitZ();  // the world's vertical in c's frame
  Result<registration::IcpResult> icp =
      registration::Align(source, target_.tree(), target_.normals(), ToMatrix(T_cq), icp_options);
  if (!icp.ok()) return icp.status();
  const registration::IcpResult& coarse = *icp;
  auto ratio = [](const registration::IcpResult& x) { return x.solved_ratio; };
  // Refinement from the converged result with the reach cut to 3 RMSE (in [r/10, r]): pairs
  // within the configured reach that are not true correspondences (parts only one cloud saw)
  // bias the first alignment (0.3° in yaw on the tank); 3σ of its residuals keeps the true ones.
  registration::IcpResult fine = coarse;
  const bool refined = coarse.converged && !coarse.degenerate;
  if (refined) {
    registration::IcpOptions refine = icp_options;
    const double reach = static_cast<double>(options_.icp.max_correspondence_m);
    refine.max_correspondence_m =
        static_cast<float>(std::clamp(3.0 * coarse.rmse, 0.1 * reach, reach));
    Result<registration::IcpResult> second =
        registration::Align(source, target_.tree(), target_.normals(), coarse.transform, refine);
    if (!second.ok()) return second.status();
    fine = *second;
  }
  const registration::IcpResult& r = fine;
  // Overlap and fit at the configured reach (the first stage); transform, information and
  // degeneracy of the refined one (both must converge and neither be degenerate).
  a.rmse_m = coarse.rmse;
  a.inlier_ratio = coarse.inlier_ratio;
  a.degeneracy = std::min(ratio(coarse), ratio(fine));
  a.degeneracy_xyh = std::min(XyhDegeneracy(coarse), XyhDegeneracy(fine));
  a.inliers = static_cast<std::size_t>(
      std::llround(coarse.inlier_ratio * static_cast<double>(source.size())));
  a.iterations = coarse.iterations + (refined ? fine.iterations : 0);
  const bool degenerate = coarse.degenerate || fine.degenerate;
  // Partial as the refined stage found it (the transform and information are its own; without
  // a refinement it is the first stage).
  a.partial = fine.held.squaredNorm() > 0;
  const bool converged = coarse.converged && fine.converged;
  a.converged = converged;

  // The measurement: ICP's transform maps query points into c's frame, so it is T_cq and the
  // query's base pose it implies is x_c · T_icp; l = L(x_c, x_c · T_icp).
  const Pose3 T = ToPose(r.transform);
  Mat36 J_b;
  a.measured_xyh = geometry::RelativeXYH(x_c, x_c * T, nullptr, &J_b);

  // Γ: ICP's covariance (the inverse of its information, left perturbation T ← S(δ) T about
  // c's origin, δ = [δt; δθ]) carried to the retraction of x_b = x_c S(δ) T: δt_w = R_c (δt −
  // [t_T]× δθ), δφ = R_Tᵀ δθ; then through the XYH Jacobian of L with respect to x_b.
  bool have_gamma = false;
  if (!degenerate) {
    // With solve_xyh, the covariance of the solved motions P (XyhBasis): P (Pᵀ I P)⁻¹ Pᵀ, the
    // held ones certain. P spans the same motions about c's origin as about the centroid
    // (A⁻¹ P = P·[I, [c]×·up; 0, 1] in its columns: c × up is horizontal). Otherwise I⁻¹.
    Mat6 C = Mat6::Zero();
    bool ok = false;
    if (options_.icp.solve_xyh) {
      const Eigen::Matrix<double, 6, 3> P = registration::XyhBasis(icp_options.up);
      Mat3 Ir = P.transpose() * r.information * P;
      if (a.partial) {
        // The held motion h (about the centroid) about c's origin, δ_o = A⁻¹ δ_c with
        // A⁻¹ = [I, [c]×; 0, I], in P's coordinates: u. The match says nothing along u: Γ's
        // variance there is kHeldVariance, the other two keep their information.
        const registration::Vec6& h = fine.held;
        registration::Vec6 h_o = h;
        h_o.head<3>() += geometry::Hat(r.centre) * h.tail<3>();
        const Vec3 u = (P.transpose() * h_o).normalized();
        const Vec3 q2 =
            (std::abs(u.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(u).normalized();
        Mat3 Q;
        Q << u, q2, u.cross(q2);
        const Mat3 Iq = Q.transpose() * Ir * Q;
        Mat3 strong = Mat3::Zero();  // the information without u, and 1 / kHeldVariance along it
        strong(0, 0) = 1.0 / kHeldVariance;
        strong.bottomRightCorner<2, 2>() = Iq.bottomRightCorner<2, 2>();
        Ir = Q * strong * Q.transpose();
      }
      const Eigen::LDLT<Mat3> ldlt(Ir);
      ok = PositiveDefinite(ldlt);
      if (ok) C = P * ldlt.solve(Mat3::Identity()) * P.transpose();
    } else {
      const Eigen::LDLT<Mat6> ldlt(r.information);
      ok = PositiveDefinite(ldlt);
      if (ok) C = ldlt.solve(Mat6::Identity());
    }
    if (ok) {
      Mat6 K = Mat6::Zero();
      K.topLeftCorner<3, 3>() = x_c.R;
      K.topRightCorner<3, 3>() = -x_c.R * geometry::Hat(T.t);
      K.bottomRightCorner<3, 3>() = T.R.transpose();
      const Eigen::Matrix<double, 3, 6> F = J_b * K;
      const Mat3 gamma = F * C * F.transpose();
      if (gamma.allFinite()) {
        a.covariance =
            FloorCovariance(0.5 * (gamma + gamma.transpose()), options_.covariance_floor_xyh);
        OverlapTimes(clouds[c], clouds[query], T, options_.icp.max_correspondence_m, a);
        a.covariance.diagonal() += (a.drift_u_candidate + a.drift_u_query) * options_.drift_xyh;
        have_gamma = true;
        Vec3 d = a.measured_xyh - a.predicted_xyh;
        d[2] = geometry::WrapAngle(d[2]);
        const Mat3 S = candidate.covariance + a.covariance;
        Eigen::LLT<Mat3> llt(S);
        a.consistency_chi2 = llt.info() == Eigen::Success ? d.dot(llt.solve(d))
                                                          : std::numeric_limits<double>::infinity();
      }
    }
  }

  // Validation, in order. ICP reports a degenerate result as not converged as well, so the
  // degeneracy test comes first: kNotConverged is a failure to converge for any other reason.
  if (degenerate) {
    a.reason = LoopRejection::kDegenerate;
  } else if (!converged) {
    a.reason = LoopRejection::kNotConverged;
  } else if (a.inliers < options_.min_inliers || a.inlier_ratio < options_.min_inlier_ratio) {
    a.reason = LoopRejection::kFewInliers;
  } else if (a.rmse_m > options_.max_rmse_m) {
    a.reason = LoopRejection::kRmse;
  } else if (!have_gamma || !(a.consistency_chi2 <= options_.consistency_gate)) {
    // Without Γ (information not invertible) the result cannot be checked either.
    a.reason = LoopRejection::kInconsistent;
  } else if (stats_.accepted >= options_.max_loop_closures ||
             graph.num_factors() >= graph.max_factors()) {
    a.reason = LoopRejection::kCapacity;
  } else {
    Result<slam::Factor> f = slam::MakeLoopXYH(c, query, a.measured_xyh, a.covariance);
    if (!f.ok()) return f.status();
    if (!graph.AddFactor(*f).ok()) {
      a.reason = LoopRejection::kCapacity;
    } else {
      a.accepted = true;
      ++stats_.accepted;
    }
  }
  ++stats_.by_reason[static_cast<std::size_t>(a.reason)];
  return a;
}

}  // namespace glossy::mission
