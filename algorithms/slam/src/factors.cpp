// SPDX-License-Identifier: MIT
#include "slam/factors.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace glossy::slam {

using geometry::Hat;
using geometry::LogSO3;
using geometry::Mat36;
using geometry::RightJacobianInverseSO3;
using geometry::WrapAngle;

namespace {

// Fixed-size Cholesky of the top-left N × N block (no heap), as an upper-triangular W.
template <int N>
bool UpperCholesky(const Mat6& information, Mat6* W) {
  const Eigen::Matrix<double, N, N> I = information.topLeftCorner<N, N>();
  Eigen::LLT<Eigen::Matrix<double, N, N>> llt(I);
  if (llt.info() != Eigen::Success) return false;
  // LLT succeeds on some indefinite inputs with tiny pivots; require clearly positive ones.
  const auto L = llt.matrixL().toDenseMatrix();
  if ((L.diagonal().array() <= 1e-12 * std::sqrt(I.diagonal().maxCoeff())).any()) return false;
  W->setZero();
  W->topLeftCorner<N, N>() = L.transpose();
  return true;
}

}  // namespace

Result<Mat6> WhitenerFromInformation(const Mat6& information, int dim) {
  GLOSSY_ASSERT(dim == 3 || dim == 6, "factor dimension %d", dim);
  const double scale = 1.0 + information.topLeftCorner(dim, dim).cwiseAbs().maxCoeff();
  if (!information.topLeftCorner(dim, dim).allFinite()) {
    return Status::Error(ErrorCode::kInvalidArgument, "information matrix is not finite");
  }
  for (int i = 0; i < dim; ++i) {
    for (int j = i + 1; j < dim; ++j) {
      if (std::abs(information(i, j) - information(j, i)) > 1e-9 * scale) {
        return Status::Error(ErrorCode::kInvalidArgument, "information matrix is not symmetric");
      }
    }
  }
  Mat6 W;
  const bool ok = dim == 6 ? UpperCholesky<6>(information, &W) : UpperCholesky<3>(information, &W);
  if (!ok) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "information matrix is not positive definite");
  }
  return W;
}

Result<Mat6> WhitenerFromVariances(const Vec6& variances, int dim) {
  Mat6 W = Mat6::Zero();
  for (int i = 0; i < dim; ++i) {
    if (!(variances[i] > 0) || !std::isfinite(variances[i])) {
      return Status::Error(ErrorCode::kInvalidArgument, "variance %d is %g, not positive", i,
                           variances[i]);
    }
    W(i, i) = 1.0 / std::sqrt(variances[i]);
  }
  return W;
}

namespace {

// Residual and (unwhitened) Jacobians of each kind; J pointers may be null.
Vec6 Evaluate(const Factor& f, const Pose3& xa, const Pose3& xb, Mat6* Ja, Mat6* Jb) {
  Vec6 e = Vec6::Zero();
  switch (f.type) {
    case FactorType::kPrior: {
      const Vec3 phi = LogSO3(f.measured_pose.R.transpose() * xa.R);
      e.head<3>() = xa.t - f.measured_pose.t;
      e.tail<3>() = phi;
      if (Ja) {
        Ja->setZero();
        Ja->topLeftCorner<3, 3>().setIdentity();
        Ja->bottomRightCorner<3, 3>() = RightJacobianInverseSO3(phi);
      }
      break;
    }
    case FactorType::kBetween: {
      const Mat3& Rm = f.measured_pose.R;
      const Vec3 t_ab = xa.R.transpose() * (xb.t - xa.t);
      const Mat3 E = Rm.transpose() * xa.R.transpose() * xb.R;
      Eigen::Quaterniond q(E);
      q.normalize();
      if (q.w() < 0) q.coeffs() = -q.coeffs();
      const Vec3 v = q.vec();
      e.head<3>() = t_ab - f.measured_pose.t;
      e.tail<3>() = 2.0 * v;
      const Mat3 wI_plus = q.w() * Mat3::Identity() + Hat(v);
      const Mat3 wI_minus = q.w() * Mat3::Identity() - Hat(v);
      if (Ja) {
        Ja->setZero();
        Ja->topLeftCorner<3, 3>() = -xa.R.transpose();
        Ja->topRightCorner<3, 3>() = Hat(t_ab);
        Ja->bottomRightCorner<3, 3>() = -wI_minus * Rm.transpose();
      }
      if (Jb) {
        Jb->setZero();
        Jb->topLeftCorner<3, 3>() = xa.R.transpose();
        Jb->bottomRightCorner<3, 3>() = wI_plus;
      }
      break;
    }
    case FactorType::kOdometryXYH:
    case FactorType::kLoopXYH: {
      Mat36 A, B;
      const Vec3 u = geometry::RelativeXYH(xa, xb, Ja ? &A : nullptr, Jb ? &B : nullptr);
      e.head<3>() = u - f.measured;
      e[2] = WrapAngle(e[2]);
      if (Ja) {
        Ja->setZero();
        Ja->topRows<3>() = A;
      }
      if (Jb) {
        Jb->setZero();
        Jb->topRows<3>() = B;
      }
      break;
    }
    case FactorType::kAbsoluteZPR: {
      Mat36 A;
      const Vec3 v = geometry::AbsoluteZPR(xa, Ja ? &A : nullptr);
      e.head<3>() = v - f.measured;
      e[1] = WrapAngle(e[1]);
      e[2] = WrapAngle(e[2]);
      if (Ja) {
        Ja->setZero();
        Ja->topRows<3>() = A;
      }
      break;
    }
  }
  return e;
}

}  // namespace

Vec6 Residual(const Factor& f, const Pose3& x_a, const Pose3& x_b) {
  return Evaluate(f, x_a, x_b, nullptr, nullptr);
}

void Linearize(const Factor& f, const Pose3& x_a, const Pose3& x_b, Linearization* out) {
  const bool binary = !IsUnary(f.type);
  const Vec6 e = Evaluate(f, x_a, x_b, &out->J_a, binary ? &out->J_b : nullptr);
  const Mat6& W = f.sqrt_information;
  out->error.noalias() = W * e;
  out->J_a = W * out->J_a;
  if (binary) {
    out->J_b = W * out->J_b;
  } else {
    out->J_b.setZero();
  }
}

double FactorChi2(const Factor& f, const Pose3& x_a, const Pose3& x_b) {
  return (f.sqrt_information * Residual(f, x_a, x_b)).squaredNorm();
}

namespace {

Result<Factor> Build(FactorType type, std::uint32_t a, std::uint32_t b, Result<Mat6> W) {
  if (!W.ok()) return W.status();
  if (!IsUnary(type) && a == b) {
    return Status::Error(ErrorCode::kInvalidArgument, "factor connects variable %u to itself", a);
  }
  Factor f;
  f.type = type;
  f.a = a;
  f.b = IsUnary(type) ? a : b;
  f.sqrt_information = W.value();
  return f;
}

}  // namespace

Result<Factor> MakePrior(std::uint32_t var, const Pose3& prior, const Vec6& variances) {
  Result<Factor> f = Build(FactorType::kPrior, var, var, WhitenerFromVariances(variances, 6));
  if (f.ok()) f->measured_pose = prior;
  return f;
}

Result<Factor> MakeBetween(std::uint32_t a, std::uint32_t b, const Pose3& measured,
                           const Mat6& information) {
  Result<Factor> f = Build(FactorType::kBetween, a, b, WhitenerFromInformation(information, 6));
  if (f.ok()) f->measured_pose = measured;
  return f;
}

Result<Factor> MakeOdometryXYH(std::uint32_t a, std::uint32_t b, const Vec3& measured,
                               const Vec3& variances) {
  Vec6 v = Vec6::Ones();
  v.head<3>() = variances;
  Result<Factor> f = Build(FactorType::kOdometryXYH, a, b, WhitenerFromVariances(v, 3));
  if (f.ok()) f->measured = measured;
  return f;
}

Result<Factor> MakeAbsoluteZPR(std::uint32_t var, const Vec3& measured, const Vec3& variances) {
  Vec6 v = Vec6::Ones();
  v.head<3>() = variances;
  Result<Factor> f = Build(FactorType::kAbsoluteZPR, var, var, WhitenerFromVariances(v, 3));
  if (f.ok()) f->measured = measured;
  return f;
}

Result<Factor> MakeLoopXYH(std::uint32_t a, std::uint32_t b, const Vec3& measured,
                           const Mat3& covariance) {
  Mat6 info = Mat6::Identity();
  Eigen::LLT<Mat3> llt(covariance);
  if (!covariance.allFinite() || llt.info() != Eigen::Success) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "loop-closure covariance is not positive definite");
  }
  info.topLeftCorner<3, 3>() = llt.solve(Mat3::Identity());
  info.topLeftCorner<3, 3>() =
      0.5 * (info.topLeftCorner<3, 3>() + info.topLeftCorner<3, 3>().transpose()).eval();
  Result<Factor> f = Build(FactorType::kLoopXYH, a, b, WhitenerFromInformation(info, 3));
  if (f.ok()) f->measured = measured;
  return f;
}

}  // namespace glossy::slam
