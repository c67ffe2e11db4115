// SPDX-License-Identifier: MIT
#pragma once

#include "slam/g2o_io.hpp"

namespace glossy::bench {

/// Outcome of the Ceres reference solve.
struct CeresResult {
  double seconds = 0;  ///< Wall time of ceres::Solve.
  double chi2 = 0;     ///< Σ eᵀ I e at the solution (twice Ceres' cost).
  int iterations = 0;
};

/// Solves `g2o` with Ceres from the file's vertices, first pose fixed: positions and Eigen
/// quaternions as parameters, the residual [p_ab − p̃; 2 vec(q̃⁻¹ q_ab)] whitened by the
/// square root of the information, Levenberg–Marquardt with SPARSE_NORMAL_CHOLESKY.
CeresResult SolveWithCeres(const slam::G2oGraph& g2o);

}  // namespace glossy::bench
