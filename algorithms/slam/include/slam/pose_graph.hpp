// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "alloc/arena.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"
#include "slam/factors.hpp"

namespace glossy::slam {

/// The variables (6-DoF submap base poses) and factors of Eq. 3, in fixed-capacity storage
/// from an arena. Variables and factors are only ever appended.
class PoseGraph {
 public:
  PoseGraph() = default;
  PoseGraph(const PoseGraph&) = delete;
  PoseGraph& operator=(const PoseGraph&) = delete;

  /// Arena bytes Init takes for the given capacities.
  static std::size_t RequiredBytes(std::size_t max_variables, std::size_t max_factors);

  /// Takes storage for the capacities from `arena`.
  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_variables,
                            std::size_t max_factors);

  /// Appends a variable with its initial value; a fixed variable is never moved by the solver.
  [[nodiscard]] Result<std::uint32_t> AddVariable(const Pose3& initial, bool fixed = false);

  /// Appends a factor; its variables must exist.
  [[nodiscard]] Status AddFactor(const Factor& factor);
  /// Removes the factors added after the first `count` (a no-op when there are not more). A
  /// solver that saw them must start afresh (PoseGraphSolver::Update does after a failed call).
  void TruncateFactors(std::size_t count) noexcept {
    if (count < num_factors_) num_factors_ = count;
  }

  [[nodiscard]] std::size_t num_variables() const { return num_variables_; }
  [[nodiscard]] std::size_t num_factors() const { return num_factors_; }
  [[nodiscard]] std::size_t max_variables() const { return values_.size(); }
  [[nodiscard]] std::size_t max_factors() const { return factors_.size(); }

  [[nodiscard]] const Pose3& value(std::uint32_t v) const { return values_[v]; }
  void set_value(std::uint32_t v, const Pose3& x) { values_[v] = x; }
  [[nodiscard]] bool fixed(std::uint32_t v) const { return fixed_[v]; }
  [[nodiscard]] const Factor& factor(std::size_t i) const { return factors_[i]; }
  [[nodiscard]] std::span<const Factor> factors() const { return factors_.first(num_factors_); }

  /// Σ eᵀ I e over all factors at the current values (the χ² of Eq. 3).
  [[nodiscard]] double Chi2() const;

  /// Capacity use of variables and of factors (refused additions count as overflows).
  [[nodiscard]] alloc::ResourceStats VariableStats() const;
  [[nodiscard]] alloc::ResourceStats FactorStats() const;

 private:
  std::span<Pose3> values_;
  std::span<bool> fixed_;
  std::span<Factor> factors_;
  std::size_t num_variables_ = 0;
  std::size_t num_factors_ = 0;
  std::uint64_t variable_overflows_ = 0;
  std::uint64_t factor_overflows_ = 0;
};

}  // namespace glossy::slam
