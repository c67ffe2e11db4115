// SPDX-License-Identifier: MIT
#include "slam/pose_graph.hpp"

namespace glossy::slam {

std::size_t PoseGraph::RequiredBytes(std::size_t max_variables, std::size_t max_factors) {
  return max_variables * (sizeof(Pose3) + sizeof(bool)) + max_factors * sizeof(Factor) + 3 * 64;
}

Status PoseGraph::Init(alloc::Arena& arena, std::size_t max_variables, std::size_t max_factors) {
  if (!values_.empty())
    return Status::Error(ErrorCode::kFailedPrecondition, "pose graph: Init twice");
  if (max_variables == 0 || max_variables > UINT32_MAX / 2) {
    return Status::Error(ErrorCode::kInvalidArgument, "pose graph: %zu variables", max_variables);
  }
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(values_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(fixed_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(factors_, max_factors));
  return Status::Ok();
}

Result<std::uint32_t> PoseGraph::AddVariable(const Pose3& initial, bool fixed) {
  if (num_variables_ == values_.size()) {
    ++variable_overflows_;
    return Status::Error(ErrorCode::kCapacityExceeded, "pose graph: variable capacity %zu reached",
                         values_.size());
  }
  if (!initial.R.allFinite() || !initial.t.allFinite()) {
    return Status::Error(ErrorCode::kInvalidArgument, "pose graph: initial value is not finite");
  }
  const auto v = static_cast<std::uint32_t>(num_variables_++);
  values_[v] = initial;
  fixed_[v] = fixed;
  return v;
}

Status PoseGraph::AddFactor(const Factor& factor) {
  if (num_factors_ == factors_.size()) {
    ++factor_overflows_;
    return Status::Error(ErrorCode::kCapacityExceeded, "pose graph: factor capacity %zu reached",
                         factors_.size());
  }
  if (factor.a >= num_variables_ || factor.b >= num_variables_) {
    return Status::Error(ErrorCode::kNotFound, "pose graph: factor on missing variable %u",
                         factor.a >= num_variables_ ? factor.a : factor.b);
  }
  if (!IsUnary(factor.type) && factor.a == factor.b) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "pose graph: factor connects variable %u to itself", factor.a);
  }
  factors_[num_factors_++] = factor;
  return Status::Ok();
}

double PoseGraph::Chi2() const {
  double chi2 = 0;
  for (const Factor& f : factors()) chi2 += FactorChi2(f, values_[f.a], values_[f.b]);
  return chi2;
}

alloc::ResourceStats PoseGraph::VariableStats() const {
  return {values_.size(), num_variables_, num_variables_, variable_overflows_};
}

alloc::ResourceStats PoseGraph::FactorStats() const {
  return {factors_.size(), num_factors_, num_factors_, factor_overflows_};
}

}  // namespace glossy::slam
