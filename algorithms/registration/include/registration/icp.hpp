// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <span>

#include "alloc/status.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"

namespace glossy::registration {

using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// ICP settings; the defaults follow PCL's IterativeClosestPoint where it has one. Align refuses
/// options that Validate refuses.
struct IcpOptions {
  enum class Method : std::uint8_t { kPointToPoint, kPointToPlane };
  Method method = Method::kPointToPoint;
  float max_correspondence_m = 0.05f;  ///< Pairs farther apart are not used; (0, 1e4].
  int max_iterations = 50;             ///< [1, 1e6].
  double transformation_epsilon =
      1e-8;  ///< Converged when the step's ‖Δt‖² and 1 − cos Δθ are below.
  double relative_mse_epsilon =
      1e-5;                        ///< … or when the mean squared error changes less, relatively.
  double trim_fraction = 1.0;      ///< Keep this fraction of the closest pairs (trimmed ICP).
  double degeneracy_ratio = 1e-6;  ///< Degenerate when λ_min / λ_max of the Hessian is below.
  int min_correspondences = 6;     ///< At least 3.
  /// Solve only the horizontal translation and the rotation about `up` (about the target's
  /// centroid), the rest staying as `initial` has it; the degeneracy test is then on the
  /// weakest of those three (solved_ratio). For vehicles whose depth, roll and pitch come from
  /// absolute sensors, so that walls without the floor do not make a match degenerate in depth.
  /// Point-to-plane only.
  bool solve_xyh = false;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< The vertical in the target frame (unit).
  /// With solve_xyh: a solved motion weaker than degeneracy_ratio × the strongest of all six
  /// (the slide along a wall) is held at the initial guess instead of moving on noise, and when
  /// it is the only one the result is not degenerate: IcpResult::held is that motion, and the
  /// result measures the other two (a partial match).
  bool hold_weak = false;
};

/// The motions solve_xyh allows, as columns of [δt; δθ]: two horizontal translations
/// (orthogonal to `up`) and the rotation about `up`. `up` must be a unit vector.
[[nodiscard]] Eigen::Matrix<double, 6, 3> XyhBasis(const Eigen::Vector3d& up);

/// Ok when every field of `o` is finite and in its range (documented at each field; epsilons
/// non-negative, trim_fraction in (0, 1], degeneracy_ratio in [0, 1)); else an error naming the
/// field and its value.
[[nodiscard]] Status Validate(const IcpOptions& o);

/// The outcome of an alignment of source onto target.
struct IcpResult {
  Mat4 transform = Mat4::Identity();  ///< Maps source points into the target frame.
  Mat6 hessian = Mat6::Zero();        ///< Σ JᵀJ at the solution, tangent order [δt; δθ], the
                                ///< rotation about the target frame's origin (T ← Exp(δ) T).
  Mat6 information = Mat6::Zero();  ///< hessian / σ², σ² the residual variance (for Γ).
  Vec6 eigenvalues = Vec6::Zero();  ///< Ascending, of the point-to-plane Hessian when target
                                    ///< normals are given (else of `hessian`), both taken with
                                    ///< the rotation about `centre`: the degeneracy measure,
                                    ///< independent of where the clouds sit.
  Mat6 degeneracy_hessian = Mat6::Zero();  ///< The Hessian `eigenvalues` are of, [δt; δθ] with
                                           ///< the rotation about `centre`.
  /// λ_min of degeneracy_hessian over the solved motions (all six, or XyhBasis with solve_xyh)
  /// over its λ_max over all six: the quantity degeneracy_ratio bounds; 0 without a positive
  /// eigenvalue.
  double solved_ratio = 0;
  /// The one motion held (hold_weak), a unit vector of [δt; δθ] with the rotation about
  /// `centre`; zero when none was. solved_ratio is then that of the other two.
  Vec6 held = Vec6::Zero();
  double radius = 0;  ///< RMS distance of the target points from `centre` (m): the lever arm
                      ///< that puts δθ in metres when directions are compared.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< The target's centroid (target frame).
  double fitness = 0;  ///< PCL's fitness score: mean squared distance to the nearest target point.
  double rmse = 0;     ///< Over the correspondences used in the last iteration.
  double inlier_ratio = 0;  ///< Source points with a target point within max_correspondence_m.
  int iterations = 0;
  bool converged = false;
  bool degenerate = false;  ///< Some direction is unconstrained: do not trust the transform.
};

/// Aligns `source` to the cloud of `target` (point-to-plane needs `target_normals`, one per
/// target point; point-to-point uses them, when given, only to detect degeneracy) starting from
/// `initial`. Fails only on bad arguments; an alignment that runs
/// out of correspondences or is degenerate is reported in the result, never claimed converged.
/// The arithmetic is in double about the target's centroid, so a result does not depend on
/// where the clouds sit (the points themselves are float: give them relative to a nearby
/// origin, as features::PointCloud does, and map the result back with AbsoluteTransform).
[[nodiscard]] Result<IcpResult> Align(std::span<const Eigen::Vector3f> source,
                                      const features::KdTree& target,
                                      std::span<const features::Normal> target_normals,
                                      const Mat4& initial, const IcpOptions& options);

/// `transform`, which acts on points given relative to `origin`, as the same motion of the
/// absolute points: Tr(origin) · transform · Tr(−origin), in double.
[[nodiscard]] Mat4 AbsoluteTransform(const Mat4& transform, const Eigen::Vector3d& origin);

}  // namespace glossy::registration
