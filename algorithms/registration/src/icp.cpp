// SPDX-License-Identifier: MIT
#include "registration/icp.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace glossy::registration {
namespace {

Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double th = w.norm();
  if (th < 1e-12) return Eigen::Matrix3d::Identity() + Hat(w);
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}

// The step `step` taken about `c` (p ↦ R (p − c) + t + c) as a step about the origin.
Mat4 AboutPoint(const Mat4& step, const Eigen::Vector3d& c) {
  Mat4 out = step;
  out.topRightCorner<3, 1>() = step.topRightCorner<3, 1>() + c - step.topLeftCorner<3, 3>() * c;
  return out;
}

}  // namespace

Status Validate(const IcpOptions& o) {
  auto bad = [](const char* field, const char* range, double value) {
    return Status::Error(ErrorCode::kInvalidArgument, "icp: %s must be %s, not %g", field, range,
                         value);
  };
  const double corr = static_cast<double>(o.max_correspondence_m);
  if (!(std::isfinite(corr) && corr > 0 && corr <= 1e4)) {
    return bad("max_correspondence_m", "in (0, 1e4] m", corr);
  }
  if (o.max_iterations < 1 || o.max_iterations > 1000000) {
    return bad("max_iterations", "in [1, 1000000]", o.max_iterations);
  }
  if (!(std::isfinite(o.transformation_epsilon) && o.transformation_epsilon >= 0)) {
    return bad("transformation_epsilon", "finite and non-negative", o.transformation_epsilon);
  }
  if (!(std::isfinite(o.relative_mse_epsilon) && o.relative_mse_epsilon >= 0)) {
    return bad("relative_mse_epsilon", "finite and non-negative", o.relative_mse_epsilon);
  }
  if (!(o.trim_fraction > 0 && o.trim_fraction <= 1)) {
    return bad("trim_fraction", "in (0, 1]", o.trim_fraction);
  }
  if (!(o.degeneracy_ratio >= 0 && o.degeneracy_ratio < 1)) {
    return bad("degeneracy_ratio", "in [0, 1)", o.degeneracy_ratio);
  }
  if (o.min_correspondences < 3)
    return bad("min_correspondences", "at least 3", o.min_correspondences);
  if (o.solve_xyh && o.method == IcpOptions::Method::kPointToPoint) {
    return bad("solve_xyh", "false for point-to-point", 1.0);
  }
  if (o.hold_weak && !o.solve_xyh) return bad("hold_weak", "false without solve_xyh", 1.0);
  if (o.solve_xyh && !(std::abs(o.up.norm() - 1.0) < 1e-6)) {
    return bad("up", "a unit vector (its norm)", o.up.norm());
  }
  return Status::Ok();
}

Eigen::Matrix<double, 6, 3> XyhBasis(const Eigen::Vector3d& up) {
  // A horizontal axis from whichever of x, y is less aligned with up, then the third by the
  // cross product.
  const Eigen::Vector3d seed =
      std::abs(up.x()) < std::abs(up.y()) ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d h1 = (seed - seed.dot(up) * up).normalized();
  const Eigen::Vector3d h2 = up.cross(h1);
  Eigen::Matrix<double, 6, 3> P = Eigen::Matrix<double, 6, 3>::Zero();
  P.block<3, 1>(0, 0) = h1;
  P.block<3, 1>(0, 1) = h2;
  P.block<3, 1>(3, 2) = up;
  return P;
}

Mat4 AbsoluteTransform(const Mat4& transform, const Eigen::Vector3d& origin) {
  return AboutPoint(transform, origin);
}

Result<IcpResult> Align(std::span<const Eigen::Vector3f> source, const features::KdTree& target,
                        std::span<const features::Normal> target_normals, const Mat4& initial,
                        const IcpOptions& o) {
  const bool plane = o.method == IcpOptions::Method::kPointToPlane;
  if (source.empty() || target.size() == 0) {
    return Status::Error(ErrorCode::kInvalidArgument, "icp: empty source or target");
  }
  if (plane && target_normals.size() != target.size()) {
    return Status::Error(ErrorCode::kInvalidArgument, "icp: %zu target normals for %zu points",
                         target_normals.size(), target.size());
  }
  GLOSSY_RETURN_IF_ERROR(Validate(o));
  if (!initial.allFinite())
    return Status::Error(ErrorCode::kInvalidArgument, "icp: initial transform is not finite");
  const auto tp = target.points();
  const float max_d2 = o.max_correspondence_m * o.max_correspondence_m;
  IcpResult r;
  r.transform = initial;
  // Residuals and Jacobians are taken about the target's centroid c: with the rotation about
  // the frame's origin, a cloud 1 km away couples rotation and translation so strongly that the
  // Hessian looks degenerate, and the closed form's moments cancel catastrophically.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& q : tp) c += q.cast<double>();
  c /= static_cast<double>(tp.size());
  r.centre = c;
  double radius2 = 0;
  for (const Eigen::Vector3f& q : tp) radius2 += (q.cast<double>() - c).squaredNorm();
  r.radius = std::sqrt(radius2 / static_cast<double>(tp.size()));
  const Eigen::Matrix<double, 6, 3> xyh =
      o.solve_xyh ? XyhBasis(o.up) : Eigen::Matrix<double, 6, 3>::Zero();
  double prev_mse = -1;

  // One pass over the source: accumulate the linear system of the current iteration.
  struct Pass {
    std::size_t used = 0, inliers = 0;
    double sse = 0;
    Mat6 H = Mat6::Zero();
    Mat6 H_plane = Mat6::Zero();  // point-to-plane Hessian, when normals exist (degeneracy)
    Vec6 g = Vec6::Zero();
    Eigen::Vector3d mean_p = Eigen::Vector3d::Zero(), mean_q = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  };
  auto accumulate = [&](const Mat4& T, double trim_d2, Pass& pass) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    pass = Pass{};
    for (const Eigen::Vector3f& s : source) {
      const Eigen::Vector3d p = R * s.cast<double>() + t;
      std::uint32_t j;
      float d2;
      if (!target.Nearest1(p.cast<float>(), &j, &d2, max_d2)) continue;
      ++pass.inliers;
      if (static_cast<double>(d2) > trim_d2) continue;
      const Eigen::Vector3d q = tp[j].cast<double>() - c;
      const Eigen::Vector3d pc = p - c;
      if (!target_normals.empty() && target_normals[j].valid) {
        Vec6 Jn;
        Jn.head<3>() = target_normals[j].n.cast<double>();
        Jn.tail<3>() = pc.cross(Jn.head<3>());
        pass.H_plane.noalias() += Jn * Jn.transpose();
      }
      if (plane) {
        if (!target_normals[j].valid) continue;
        const Eigen::Vector3d n = target_normals[j].n.cast<double>();
        const double e = (pc - q).dot(n);
        Vec6 J;
        J.head<3>() = n;
        J.tail<3>() = pc.cross(n);  // d/dω of (Exp(ω) (p − c))·n at ω = 0
        pass.H.noalias() += J * J.transpose();
        pass.g.noalias() += J * e;
        pass.sse += e * e;
      } else {
        Eigen::Matrix<double, 3, 6> J;
        J.leftCols<3>().setIdentity();
        J.rightCols<3>() = -Hat(pc);
        pass.H.noalias() += J.transpose() * J;
        pass.sse += (pc - q).squaredNorm();
        pass.mean_p += pc;
        pass.mean_q += q;
        pass.cross.noalias() += pc * q.transpose();
      }
      ++pass.used;
    }
  };

  Pass pass;
  for (int iter = 0; iter < o.max_iterations; ++iter) {
    r.iterations = iter + 1;
    double trim_d2 = std::numeric_limits<double>::infinity();
    if (o.trim_fraction < 1.0) {
      // The trimming radius: the distance below which trim_fraction of the pairs lie, found by
      // bisection over the squared distance (no per-point storage).
      double lo = 0, hi = max_d2;
      for (int b = 0; b < 30; ++b) {
        const double mid = 0.5 * (lo + hi);
        Pass probe;
        accumulate(r.transform, mid, probe);
        if (static_cast<double>(probe.used) >=
            o.trim_fraction * static_cast<double>(probe.inliers)) {
          hi = mid;
        } else {
          lo = mid;
        }
      }
      trim_d2 = hi;
    }
    accumulate(r.transform, trim_d2, pass);
    if (pass.used < static_cast<std::size_t>(o.min_correspondences)) {
      r.converged = false;
      break;
    }
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    if (plane) {
      // Gauss-Newton step, halved until the point-to-plane error does not grow (at most 5
      // times): a full step from a poor start can overshoot and lose the overlap.
      Vec6 x;
      if (o.solve_xyh) {
        // The step within the allowed motions: x = P y, (Pᵀ H P) y = −Pᵀ g; with hold_weak,
        // none along a motion weaker than degeneracy_ratio × the strongest of all six.
        const Eigen::Matrix3d Hr = xyh.transpose() * pass.H * xyh;
        const Eigen::Vector3d gr = xyh.transpose() * pass.g;
        if (o.hold_weak) {
          const double top =
              Eigen::SelfAdjointEigenSolver<Mat6>(pass.H, Eigen::EigenvaluesOnly).eigenvalues()[5];
          const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(Hr);
          Eigen::Vector3d y = Eigen::Vector3d::Zero();
          for (int i = 0; i < 3; ++i) {
            const double l = e.eigenvalues()[i];
            if (!(l >= o.degeneracy_ratio * top) || !(l > 0)) continue;
            y -= e.eigenvectors().col(i) * (e.eigenvectors().col(i).dot(gr) / l);
          }
          x = xyh * y;
        } else {
          x = -xyh * Eigen::LDLT<Eigen::Matrix3d>(Hr).solve(gr);
        }
      } else {
        x = -Eigen::LDLT<Mat6>(pass.H).solve(pass.g);
      }
      const double full_step = x.norm();
      const double current = pass.sse / static_cast<double>(pass.used);
      bool accepted = false;
      for (int halving = 0; halving <= 5 && !accepted; ++halving, x *= 0.5) {
        step.topLeftCorner<3, 3>() = Exp(x.tail<3>());
        step.topRightCorner<3, 1>() = x.head<3>();
        Pass probe;
        accumulate(AboutPoint(step, c) * r.transform, trim_d2, probe);
        accepted = probe.used >= static_cast<std::size_t>(o.min_correspondences) &&
                   probe.sse / static_cast<double>(probe.used) <= current * (1 + 1e-9);
      }
      if (!accepted) {
        // No step along the Gauss-Newton direction reduces the error: a minimum when the
        // proposed step was already small (≤ 1 cm / 0.01 rad), otherwise a failure.
        r.converged = full_step < 1e-2;
        break;
      }
    } else {
      // Closed form (Arun/Umeyama, no scale) on the current correspondences.
      const double n = static_cast<double>(pass.used);
      const Eigen::Vector3d mp = pass.mean_p / n, mq = pass.mean_q / n;
      const Eigen::Matrix3d C = pass.cross / n - mp * mq.transpose();
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
      if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
      const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
      step.topLeftCorner<3, 3>() = R;
      step.topRightCorner<3, 1>() = mq - R * mp;
    }
    // `step` is about the centroid; its translation is the motion at the cloud.
    r.transform = AboutPoint(step, c) * r.transform;
    const double mse = pass.sse / static_cast<double>(pass.used);
    const double cos_angle =
        std::clamp(0.5 * (step.topLeftCorner<3, 3>().trace() - 1.0), -1.0, 1.0);
    const bool small_step = step.topRightCorner<3, 1>().squaredNorm() < o.transformation_epsilon &&
                            1.0 - cos_angle < o.transformation_epsilon;
    const bool flat_mse =
        prev_mse >= 0 && std::abs(mse - prev_mse) <= o.relative_mse_epsilon * prev_mse;
    prev_mse = mse;
    if (small_step || flat_mse) {
      r.converged = true;
      break;
    }
  }

  // Final statistics at the returned transform.
  accumulate(r.transform, std::numeric_limits<double>::infinity(), pass);
  // Reported with the rotation about the target frame's origin: δ_c = A δ_o with
  // A = [I −[c]×; 0 I] (δt_c = δt_o + ω × c), so H_o = Aᵀ H_c A.
  Mat6 A = Mat6::Identity();
  A.topRightCorner<3, 3>() = -Hat(c);
  r.hessian = A.transpose() * pass.H * A;
  r.inlier_ratio = static_cast<double>(pass.inliers) / static_cast<double>(source.size());
  r.rmse = pass.used > 0 ? std::sqrt(pass.sse / static_cast<double>(pass.used)) : 0.0;
  const double sigma2 = std::max(r.rmse * r.rmse, 1e-12);
  r.information = r.hessian / sigma2;
  // Sliding along a surface is invisible to the point-to-point Hessian (it holds the pairs
  // fixed), so the degeneracy test uses the point-to-plane one whenever normals are given.
  r.degeneracy_hessian = target_normals.empty() ? pass.H : pass.H_plane;
  Eigen::SelfAdjointEigenSolver<Mat6> eig(r.degeneracy_hessian);
  r.eigenvalues = eig.eigenvalues();
  // The weakest solved motion against the strongest of all six (so that a floor, which
  // constrains none of the XYH motions, is degenerate for solve_xyh too).
  double lmin = r.eigenvalues[0];
  const double lmax = r.eigenvalues[5];
  if (o.solve_xyh) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_b(xyh.transpose() *
                                                               r.degeneracy_hessian * xyh);
    lmin = eig_b.eigenvalues()[0];
    // With hold_weak, one weak motion (the slide along a wall) was held: the result measures the
    // other two. Its direction, a unit vector of [δt; δθ] about the centroid.
    if (o.hold_weak && lmax > 0 && lmin < o.degeneracy_ratio * lmax &&
        eig_b.eigenvalues()[1] >= o.degeneracy_ratio * lmax) {
      r.held = xyh * eig_b.eigenvectors().col(0);
      lmin = eig_b.eigenvalues()[1];
    }
  }
  r.solved_ratio = lmax > 0 ? std::max(lmin, 0.0) / lmax : 0.0;
  r.degenerate = pass.used < static_cast<std::size_t>(o.min_correspondences) || !(lmax > 0) ||
                 lmin < o.degeneracy_ratio * lmax;
  if (r.degenerate) r.converged = false;
  // PCL's fitness score: mean squared nearest-neighbour distance over all source points.
  const Eigen::Matrix3d R = r.transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = r.transform.topRightCorner<3, 1>();
  double fit = 0;
  std::size_t count = 0;
  for (const Eigen::Vector3f& s : source) {
    std::uint32_t j;
    float d2;
    if (target.Nearest1((R * s.cast<double>() + t).cast<float>(), &j, &d2)) {
      fit += static_cast<double>(d2);
      ++count;
    }
  }
  r.fitness = count > 0 ? fit / static_cast<double>(count) : 0.0;
  return r;
}

}  // namespace glossy::registration
