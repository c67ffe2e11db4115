// SPDX-License-Identifier: MIT
// The Ceres peer for `glossy bench posegraph` (built only with -DGLOSSY_BENCH_CERES=ON).
#include "ceres_pose_graph.hpp"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <unordered_map>
#include <vector>

namespace glossy::bench {
namespace {

struct RelativePoseError {
  RelativePoseError(const slam::Pose3& measured, const Eigen::Matrix<double, 6, 6>& sqrt_info)
      : p_(measured.t), q_(measured.Quaternion()), sqrt_info_(sqrt_info) {}

  template <class T>
  bool operator()(const T* p_a, const T* q_a, const T* p_b, const T* q_b, T* residual) const {
    Eigen::Map<const Eigen::Matrix<T, 3, 1>> pa(p_a), pb(p_b);
    Eigen::Map<const Eigen::Quaternion<T>> qa(q_a), qb(q_b);
    const Eigen::Quaternion<T> qa_inv = qa.conjugate();
    const Eigen::Quaternion<T> q_ab = qa_inv * qb;
    const Eigen::Matrix<T, 3, 1> p_ab = qa_inv * (pb - pa);
    const Eigen::Quaternion<T> dq = q_.template cast<T>().conjugate() * q_ab;
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r.template head<3>() = p_ab - p_.template cast<T>();
    r.template tail<3>() = T(2.0) * dq.vec();
    r.applyOnTheLeft(sqrt_info_.template cast<T>());
    return true;
  }

  Eigen::Vector3d p_;
  Eigen::Quaterniond q_;
  Eigen::Matrix<double, 6, 6> sqrt_info_;
};

}  // namespace

CeresResult SolveWithCeres(const slam::G2oGraph& g2o) {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Quaterniond> rotations;
  std::unordered_map<std::uint64_t, std::size_t> index;
  positions.reserve(g2o.vertices.size());
  rotations.reserve(g2o.vertices.size());
  for (const auto& v : g2o.vertices) {
    index[v.id] = positions.size();
    positions.push_back(v.pose.t);
    rotations.push_back(v.pose.Quaternion());
  }
  ceres::Problem problem;
  ceres::Manifold* quaternion = new ceres::EigenQuaternionManifold;
  for (const auto& e : g2o.edges) {
    const Eigen::Matrix<double, 6, 6> sqrt_info = e.information.llt().matrixU();
    auto* cost = new ceres::AutoDiffCostFunction<RelativePoseError, 6, 3, 4, 3, 4>(
        new RelativePoseError(e.measured, sqrt_info));
    const std::size_t a = index.at(e.from), b = index.at(e.to);
    problem.AddResidualBlock(cost, nullptr, positions[a].data(), rotations[a].coeffs().data(),
                             positions[b].data(), rotations[b].coeffs().data());
    problem.SetManifold(rotations[a].coeffs().data(), quaternion);
    problem.SetManifold(rotations[b].coeffs().data(), quaternion);
  }
  problem.SetParameterBlockConstant(positions[0].data());
  problem.SetParameterBlockConstant(rotations[0].coeffs().data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 200;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(options, &problem, &summary);
  const auto t1 = std::chrono::steady_clock::now();
  CeresResult r;
  r.seconds = std::chrono::duration<double>(t1 - t0).count();
  r.chi2 = 2.0 * summary.final_cost;
  r.iterations = static_cast<int>(summary.iterations.size());
  return r;
}

}  // namespace glossy::bench
