// SPDX-License-Identifier: MIT
#include "slam/solver.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace glossy::slam {

std::size_t PoseGraphSolver::RequiredBytes(const Capacities& c, Mode mode) {
  const std::size_t n = c.max_variables, f = c.max_factors;
  return BlockCholesky::RequiredBytes(n, c.max_factor_blocks, f, mode == Mode::kIncremental) +
         MinimumDegreeOrdering::RequiredBytes(n, f) + n * (4 + 4 + 1 + 1 + 4 + 4 + 1) + 4 +
         f * (sizeof(std::pair<std::uint32_t, std::uint32_t>) + 8 + sizeof(Linearization) + 4 + 8) +
         n * (2 * sizeof(Pose3) + 2 * sizeof(Vec6) + sizeof(Mat6)) + 18 * 64;
}

Status PoseGraphSolver::Init(alloc::Arena& arena, const Capacities& c, Mode mode) {
  if (!pos_of_var_.empty()) {
    return Status::Error(ErrorCode::kFailedPrecondition, "solver: Init twice");
  }
  cap_ = c;
  mode_ = mode;
  GLOSSY_RETURN_IF_ERROR(chol_.Init(arena, c.max_variables, c.max_factor_blocks, c.max_factors,
                                    mode == Mode::kIncremental));
  GLOSSY_RETURN_IF_ERROR(ordering_.Init(arena, c.max_variables, c.max_factors));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(pos_of_var_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(var_of_pos_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(flags_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(dirty_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(component_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(anchored_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(adj_ptr_, c.max_variables + 1));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(adj_factor_, 2 * c.max_factors));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(factor_epoch_, c.max_factors));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(pairs_, c.max_factors));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(factor_slot_, c.max_factors));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(lin_, c.max_factors));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(lin_point_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(candidate_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(rhs_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(delta_, c.max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(columns_, c.max_variables));
  return Status::Ok();
}

Result<std::size_t> PoseGraphSolver::FactorBlocksFor(
    std::size_t num_variables, std::span<const std::pair<std::uint32_t, std::uint32_t>> pairs,
    std::span<const std::uint8_t> fixed) {
  GLOSSY_ASSERT(fixed.size() >= num_variables, "%zu fixed flags for %zu variables", fixed.size(),
                num_variables);
  // As Reorder: compact indices of the free variables, the newest last, the ordering.
  std::vector<std::int64_t> compact(num_variables, -1);
  std::size_t num_free = 0;
  for (std::size_t v = 0; v < num_variables; ++v) {
    if (!fixed[v]) compact[v] = static_cast<std::int64_t>(num_free++);
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> free_pairs;
  for (const auto& [a, b] : pairs) {
    GLOSSY_ASSERT(a < num_variables && b < num_variables, "pair (%u, %u) of %zu", a, b,
                  num_variables);
    if (compact[a] >= 0 && compact[b] >= 0 && a != b) {
      free_pairs.emplace_back(static_cast<std::uint32_t>(compact[a]),
                              static_cast<std::uint32_t>(compact[b]));
    }
  }
  std::vector<std::byte> memory(MinimumDegreeOrdering::RequiredBytes(num_free, free_pairs.size()));
  alloc::Arena arena(memory);
  MinimumDegreeOrdering ordering;
  GLOSSY_RETURN_IF_ERROR(ordering.Init(arena, num_free, free_pairs.size()));
  std::vector<std::uint8_t> last(num_free, 0);
  if (num_free > 0) last[num_free - 1] = 1;
  std::vector<std::uint32_t> order(num_free), position(num_free);
  GLOSSY_RETURN_IF_ERROR(ordering.Compute(num_free, free_pairs, last, order));
  for (std::size_t p = 0; p < num_free; ++p) position[order[p]] = static_cast<std::uint32_t>(p);
  for (auto& [a, b] : free_pairs) {
    const std::uint32_t pa = position[a], pb = position[b];
    a = std::max(pa, pb);
    b = std::min(pa, pb);
  }
  return BlockCholesky::CountBlocks(num_free, free_pairs);
}

PoseGraphSolver::VariableName PoseGraphSolver::NameOf(std::uint32_t v) const {
  VariableName name;
  if (v < names_.size()) {
    std::snprintf(name.text, sizeof(name.text), "vertex %llu",
                  static_cast<unsigned long long>(names_[v]));
  } else {
    std::snprintf(name.text, sizeof(name.text), "variable %u", v);
  }
  return name;
}

Status PoseGraphSolver::CheckAnchored(const PoseGraph& graph) {
  const auto n = static_cast<std::uint32_t>(graph.num_variables());
  auto find = [&](std::uint32_t v) {
    while (component_[v] != v) {
      component_[v] = component_[component_[v]];  // path halving
      v = component_[v];
    }
    return v;
  };
  for (std::uint32_t v = 0; v < n; ++v) {
    component_[v] = v;
    anchored_[v] = graph.fixed(v) ? 1 : 0;
  }
  for (const Factor& f : graph.factors()) {
    if (f.type == FactorType::kPrior) anchored_[f.a] = 1;
    if (IsUnary(f.type)) continue;
    const std::uint32_t ra = find(f.a), rb = find(f.b);
    if (ra != rb) component_[std::max(ra, rb)] = std::min(ra, rb);
  }
  for (std::uint32_t v = 0; v < n; ++v) {
    if (anchored_[v]) anchored_[find(v)] = 1;
  }
  std::size_t loose = 0;
  std::uint32_t first = 0;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (anchored_[find(v)]) continue;
    if (loose++ == 0) first = v;
  }
  if (loose == 0) return Status::Ok();
  return Status::Error(ErrorCode::kFailedPrecondition,
                       "%s is not connected through factors to a fixed vertex or a prior "
                       "(%zu unanchored in all)",
                       NameOf(first).text, loose);
}

Status PoseGraphSolver::CheckFinite(std::span<const Pose3> values, std::size_t n,
                                    const char* what) const {
  for (std::size_t v = 0; v < n; ++v) {
    if (!values[v].t.allFinite() || !values[v].R.allFinite()) {
      return Status::Error(ErrorCode::kOutOfRange, "%s: the value of %s is not finite", what,
                           NameOf(static_cast<std::uint32_t>(v)).text);
    }
  }
  return Status::Ok();
}

std::int32_t PoseGraphSolver::Position(std::uint32_t v) const {
  return v < seen_variables_ ? pos_of_var_[v] : -1;
}

Status PoseGraphSolver::Reorder(const PoseGraph& graph) {
  const std::size_t n = graph.num_variables();
  factorized_ = false;
  if (n > cap_.max_variables || graph.num_factors() > cap_.max_factors) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "solver: %zu variables and %zu factors exceed capacity %zu/%zu", n,
                         graph.num_factors(), cap_.max_variables, cap_.max_factors);
  }
  // Compact indices of the free variables, in variable order.
  num_free_ = 0;
  std::uint32_t newest = 0;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (graph.fixed(v)) {
      pos_of_var_[v] = -1;
    } else {
      var_of_pos_[num_free_] = v;  // temporarily: compact index → variable
      pos_of_var_[v] = static_cast<std::int32_t>(num_free_);
      newest = static_cast<std::uint32_t>(num_free_);
      ++num_free_;
    }
  }
  std::size_t num_pairs = 0;
  for (const Factor& f : graph.factors()) {
    if (IsUnary(f.type) || pos_of_var_[f.a] < 0 || pos_of_var_[f.b] < 0) continue;
    pairs_[num_pairs++] = {static_cast<std::uint32_t>(pos_of_var_[f.a]),
                           static_cast<std::uint32_t>(pos_of_var_[f.b])};
  }
  for (std::size_t i = 0; i < num_free_; ++i) flags_[i] = 0;
  if (num_free_ > 0) flags_[newest] = 1;
  // The order lands in rhs_-sized scratch: reuse factor_slot_ is too small; use candidate_?
  // var_of_pos_ holds compact → variable; compute the order into a scratch of uint32.
  std::span<std::uint32_t> order(reinterpret_cast<std::uint32_t*>(delta_.data()), num_free_);
  static_assert(sizeof(Vec6) >= sizeof(std::uint32_t));
  GLOSSY_RETURN_IF_ERROR(
      ordering_.Compute(num_free_, pairs_.first(num_pairs), flags_.first(num_free_), order));
  // order[position] = compact index; translate to variables.
  for (std::size_t p = 0; p < num_free_; ++p) {
    reinterpret_cast<std::uint32_t*>(rhs_.data())[p] = var_of_pos_[order[p]];
  }
  for (std::size_t p = 0; p < num_free_; ++p) {
    var_of_pos_[p] = reinterpret_cast<std::uint32_t*>(rhs_.data())[p];
    pos_of_var_[var_of_pos_[p]] = static_cast<std::int32_t>(p);
  }
  seen_variables_ = n;
  return Analyze(graph, /*keep=*/false);
}

Status PoseGraphSolver::Extend(const PoseGraph& graph) {
  for (std::size_t v = seen_variables_; v < graph.num_variables(); ++v) {
    if (graph.fixed(static_cast<std::uint32_t>(v))) {
      pos_of_var_[v] = -1;
    } else {
      pos_of_var_[v] = static_cast<std::int32_t>(num_free_);
      var_of_pos_[num_free_++] = static_cast<std::uint32_t>(v);
    }
  }
  seen_variables_ = graph.num_variables();
  return Analyze(graph, /*keep=*/true);
}

bool PoseGraphSolver::BlockOf(const Factor& f,
                              std::pair<std::uint32_t, std::uint32_t>* block) const {
  if (IsUnary(f.type) || pos_of_var_[f.a] < 0 || pos_of_var_[f.b] < 0) return false;
  const auto pa = static_cast<std::uint32_t>(pos_of_var_[f.a]);
  const auto pb = static_cast<std::uint32_t>(pos_of_var_[f.b]);
  *block = {std::max(pa, pb), std::min(pa, pb)};
  return true;
}

std::int64_t PoseGraphSolver::SlotOf(const Factor& f) const {
  std::pair<std::uint32_t, std::uint32_t> block;
  return BlockOf(f, &block) ? chol_.Find(block.first, block.second) : -1;
}

Status PoseGraphSolver::Analyze(const PoseGraph& graph, bool keep) {
  factorized_ = false;
  if (graph.num_factors() > cap_.max_factors) {
    return Status::Error(ErrorCode::kCapacityExceeded, "solver: %zu factors, capacity %zu",
                         graph.num_factors(), cap_.max_factors);
  }
  GLOSSY_RETURN_IF_ERROR(CheckAnchored(graph));
  std::size_t num_pairs = 0;
  for (const Factor& f : graph.factors()) {
    std::pair<std::uint32_t, std::uint32_t> block;
    if (BlockOf(f, &block)) pairs_[num_pairs++] = block;
  }
  GLOSSY_RETURN_IF_ERROR(chol_.Analyze(num_free_, pairs_.first(num_pairs), keep));
  BuildAdjacency(graph);
  for (std::size_t i = 0; i < graph.num_factors(); ++i) {
    factor_slot_[i] = SlotOf(graph.factor(i));
    GLOSSY_ASSERT(factor_slot_[i] >= 0 || IsUnary(graph.factor(i).type) ||
                      pos_of_var_[graph.factor(i).a] < 0 || pos_of_var_[graph.factor(i).b] < 0,
                  "factor %zu has no block", i);
  }
  factorized_ = false;
  return Status::Ok();
}

void PoseGraphSolver::BuildAdjacency(const PoseGraph& graph) {
  const std::size_t nv = graph.num_variables();
  for (std::size_t v = 0; v <= nv; ++v) adj_ptr_[v] = 0;
  for (const Factor& f : graph.factors()) {
    ++adj_ptr_[f.a + 1];
    if (!IsUnary(f.type)) ++adj_ptr_[f.b + 1];
  }
  for (std::size_t v = 0; v < nv; ++v) adj_ptr_[v + 1] += adj_ptr_[v];
  // Fill cursors in the marginal scratch (columns_ holds no state between calls).
  std::span<std::uint32_t> cursor(reinterpret_cast<std::uint32_t*>(columns_.data()), nv);
  for (std::size_t v = 0; v < nv; ++v) cursor[v] = adj_ptr_[v];
  for (std::size_t i = 0; i < graph.num_factors(); ++i) {
    const Factor& f = graph.factor(i);
    adj_factor_[cursor[f.a]++] = static_cast<std::uint32_t>(i);
    if (!IsUnary(f.type)) adj_factor_[cursor[f.b]++] = static_cast<std::uint32_t>(i);
  }
}

void PoseGraphSolver::Relinearize(const PoseGraph& graph, std::size_t i) {
  const Factor& f = graph.factor(i);
  Linearize(f, lin_point_[f.a], lin_point_[f.b], &lin_[i]);
}

void PoseGraphSolver::Assemble(const PoseGraph& graph) {
  for (std::size_t p = 0; p < num_free_; ++p) {
    chol_.HDiag(p).setZero();
    rhs_[p].setZero();
  }
  for (std::size_t s = 0; s < chol_.num_blocks(); ++s) chol_.HOff(s).setZero();
  for (std::size_t i = 0; i < graph.num_factors(); ++i) {
    const Factor& f = graph.factor(i);
    const Linearization& l = lin_[i];
    const std::int32_t pa = pos_of_var_[f.a];
    const std::int32_t pb = IsUnary(f.type) ? -1 : pos_of_var_[f.b];
    if (pa >= 0) {
      chol_.HDiag(static_cast<std::size_t>(pa)).noalias() += l.J_a.transpose() * l.J_a;
      rhs_[static_cast<std::size_t>(pa)].noalias() += l.J_a.transpose() * l.error;
    }
    if (pb >= 0) {
      chol_.HDiag(static_cast<std::size_t>(pb)).noalias() += l.J_b.transpose() * l.J_b;
      rhs_[static_cast<std::size_t>(pb)].noalias() += l.J_b.transpose() * l.error;
    }
    if (pa >= 0 && pb >= 0) {
      Mat6& H = chol_.HOff(static_cast<std::size_t>(factor_slot_[i]));
      if (pa > pb) {
        H.noalias() += l.J_a.transpose() * l.J_b;
      } else {
        H.noalias() += l.J_b.transpose() * l.J_a;
      }
    }
  }
}

void PoseGraphSolver::AssemblePartial(const PoseGraph& graph) {
  // Pass 1: clear what involves a flagged variable; pass 2: add every factor touching one.
  for (int pass = 0; pass < 2; ++pass) {
    ++epoch_;
    for (std::uint32_t v = 0; v < graph.num_variables(); ++v) {
      if (!flags_[v]) continue;
      const std::int32_t pv = pos_of_var_[v];
      if (pass == 0 && pv >= 0) {
        chol_.HDiag(static_cast<std::size_t>(pv)).setZero();
        rhs_[static_cast<std::size_t>(pv)].setZero();
        dirty_[static_cast<std::size_t>(pv)] = 1;
      }
      for (std::uint32_t k = adj_ptr_[v]; k < adj_ptr_[v + 1]; ++k) {
        const std::uint32_t i = adj_factor_[k];
        if (factor_epoch_[i] == epoch_) continue;
        factor_epoch_[i] = epoch_;
        const Factor& f = graph.factor(i);
        const std::int32_t pa = pos_of_var_[f.a];
        const std::int32_t pb = IsUnary(f.type) ? -1 : pos_of_var_[f.b];
        const bool both = pa >= 0 && pb >= 0;
        if (pass == 0) {
          if (both) {
            chol_.HOff(static_cast<std::size_t>(factor_slot_[i])).setZero();
            dirty_[static_cast<std::size_t>(std::min(pa, pb))] = 1;
          }
          continue;
        }
        const Linearization& l = lin_[i];
        if (pa >= 0 && flags_[f.a]) {
          chol_.HDiag(static_cast<std::size_t>(pa)).noalias() += l.J_a.transpose() * l.J_a;
          rhs_[static_cast<std::size_t>(pa)].noalias() += l.J_a.transpose() * l.error;
        }
        if (pb >= 0 && flags_[f.b]) {
          chol_.HDiag(static_cast<std::size_t>(pb)).noalias() += l.J_b.transpose() * l.J_b;
          rhs_[static_cast<std::size_t>(pb)].noalias() += l.J_b.transpose() * l.error;
        }
        if (both) {
          Mat6& H = chol_.HOff(static_cast<std::size_t>(factor_slot_[i]));
          if (pa > pb) {
            H.noalias() += l.J_a.transpose() * l.J_b;
          } else {
            H.noalias() += l.J_b.transpose() * l.J_a;
          }
        }
      }
    }
  }
}

Status PoseGraphSolver::FactorizeAndSolve(double lambda, std::span<std::uint8_t> dirty) {
  Result<std::size_t> r = chol_.Factorize(lambda, dirty);
  for (std::uint8_t& d : dirty) d = 0;
  last_refactored_ = r.ok() ? *r : 0;
  if (!r.ok()) {
    factorized_ = false;
    const std::int64_t column = chol_.failed_column();
    if (column < 0) return r.status();
    return Status::Error(r.status().code(), "%s: %s",
                         NameOf(var_of_pos_[static_cast<std::size_t>(column)]).text,
                         r.status().c_str());
  }
  factorized_ = lambda == 0;
  for (std::size_t p = 0; p < num_free_; ++p) delta_[p] = -rhs_[p];
  chol_.Solve(delta_.first(num_free_));
  for (std::size_t p = 0; p < num_free_; ++p) {
    if (!delta_[p].allFinite()) {
      factorized_ = false;
      return Status::Error(ErrorCode::kOutOfRange, "the step of %s is not finite",
                           NameOf(var_of_pos_[p]).text);
    }
  }
  return Status::Ok();
}

void PoseGraphSolver::ApplyStep(const PoseGraph& graph, std::span<Pose3> out) const {
  for (std::uint32_t v = 0; v < graph.num_variables(); ++v) {
    const std::int32_t p = pos_of_var_[v];
    out[v] = p >= 0 ? lin_point_[v].Retract(delta_[static_cast<std::size_t>(p)]) : lin_point_[v];
  }
}

double PoseGraphSolver::MaxStep() const {
  double m = 0;
  for (std::size_t p = 0; p < num_free_; ++p) m = std::max(m, delta_[p].cwiseAbs().maxCoeff());
  return m;
}

namespace {

double Chi2At(const PoseGraph& graph, std::span<const Pose3> values) {
  double chi2 = 0;
  for (const Factor& f : graph.factors()) chi2 += FactorChi2(f, values[f.a], values[f.b]);
  return chi2;
}

}  // namespace

Result<SolveSummary> PoseGraphSolver::Optimize(PoseGraph& graph, const SolverOptions& options) {
  if (graph.num_variables() > cap_.max_variables || graph.num_factors() > cap_.max_factors) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "solver: graph of %zu variables and %zu factors exceeds capacity %zu/%zu",
                         graph.num_variables(), graph.num_factors(), cap_.max_variables,
                         cap_.max_factors);
  }
  const std::size_t nv = graph.num_variables();
  for (std::uint32_t v = 0; v < nv; ++v) lin_point_[v] = graph.value(v);
  GLOSSY_RETURN_IF_ERROR(CheckFinite(lin_point_, nv, "initial values"));
  GLOSSY_RETURN_IF_ERROR(Reorder(graph));
  seen_factors_ = graph.num_factors();
  updates_since_batch_ = 0;

  SolveSummary summary;
  summary.factor_blocks = chol_.num_blocks();
  double chi2 = graph.Chi2();
  summary.initial_chi2 = chi2;
  if (!std::isfinite(chi2)) {
    // Name the first factor that is not finite itself, else the largest term of the sum.
    std::size_t worst = 0;
    double worst_chi2 = -1;
    for (std::size_t i = 0; i < graph.num_factors(); ++i) {
      const Factor& f = graph.factor(i);
      const double c = FactorChi2(f, graph.value(f.a), graph.value(f.b));
      if (!std::isfinite(c) || c > worst_chi2) {
        worst = i;
        worst_chi2 = c;
        if (!std::isfinite(c)) break;
      }
    }
    const Factor& f = graph.factor(worst);
    return Status::Error(ErrorCode::kOutOfRange,
                         "chi2 at the initial values is %g; factor %zu (%s%s%s) gives %g", chi2,
                         worst, NameOf(f.a).text, IsUnary(f.type) ? "" : ", ",
                         IsUnary(f.type) ? "" : NameOf(f.b).text, worst_chi2);
  }
  for (std::size_t i = 0; i < graph.num_factors(); ++i) Relinearize(graph, i);
  Assemble(graph);
  const bool lm = options.method == SolverOptions::Method::kLevenbergMarquardt;
  double lambda = lm ? options.initial_lambda : 0.0;
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    summary.iterations = iter + 1;
    Status s = FactorizeAndSolve(lambda);
    if (!s.ok()) {
      if (!lm) return s;
      lambda = std::max(lambda * 10.0, 1e-9);
      if (lambda > 1e12) break;
      continue;
    }
    ApplyStep(graph, candidate_);
    const double candidate_chi2 = Chi2At(graph, candidate_);
    const double step = MaxStep();
    const bool finite = std::isfinite(candidate_chi2) && CheckFinite(candidate_, nv, "").ok();
    if (!finite && !lm) {
      const Status bad = CheckFinite(candidate_, nv, "Gauss-Newton");
      if (!bad.ok()) return bad;
      return Status::Error(ErrorCode::kOutOfRange,
                           "Gauss-Newton: chi2 after iteration %d is %g (from %g)", iter + 1,
                           candidate_chi2, chi2);
    }
    if (finite && (!lm || candidate_chi2 < chi2)) {
      for (std::uint32_t v = 0; v < nv; ++v) lin_point_[v] = candidate_[v];
      for (std::size_t i = 0; i < graph.num_factors(); ++i) Relinearize(graph, i);
      Assemble(graph);
      const double decrease = (chi2 - candidate_chi2) / std::max(chi2, 1e-300);
      chi2 = candidate_chi2;
      if (lm) lambda = std::max(lambda / 10.0, 1e-12);
      if (std::abs(decrease) < options.relative_tolerance || step < options.step_tolerance) {
        summary.converged = true;
        break;
      }
    } else {
      if (finite && step < options.step_tolerance) {
        summary.converged = true;
        break;
      }
      lambda *= 10.0;  // a rejected (or non-finite) step: damp more
      if (lambda > 1e12) break;
    }
  }
  // Leave an undamped factor of the final estimate for marginals.
  GLOSSY_RETURN_IF_ERROR(FactorizeAndSolve(0.0));
  GLOSSY_RETURN_IF_ERROR(CheckFinite(lin_point_, nv, "solution"));
  if (!std::isfinite(chi2)) {
    return Status::Error(ErrorCode::kOutOfRange, "chi2 of the solution is %g", chi2);
  }
  for (std::uint32_t v = 0; v < nv; ++v) graph.set_value(v, lin_point_[v]);
  summary.final_chi2 = chi2;
  return summary;
}

Result<UpdateSummary> PoseGraphSolver::Update(PoseGraph& graph, const IncrementalOptions& options) {
  Result<UpdateSummary> r = UpdateImpl(graph, options);
  if (!r.ok()) {
    // A failed update can leave the factor and the linearisation half-changed: the next update
    // starts afresh with a batch step, and no marginal is served until then.
    seen_variables_ = 0;
    factorized_ = false;
  }
  return r;
}

Result<UpdateSummary> PoseGraphSolver::UpdateImpl(PoseGraph& graph,
                                                  const IncrementalOptions& options) {
  UpdateSummary summary;
  if (mode_ == Mode::kBatch) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "solver: initialised for batch solves, Update needs kIncremental");
  }
  if (graph.num_variables() > cap_.max_variables || graph.num_factors() > cap_.max_factors) {
    return Status::Error(ErrorCode::kCapacityExceeded, "solver: graph exceeds capacity");
  }
  const bool batch = seen_variables_ == 0 || (options.batch_interval > 0 &&
                                              updates_since_batch_ + 1 >= options.batch_interval);
  if (batch) {
    SolverOptions o;
    o.method = SolverOptions::Method::kGaussNewton;
    o.max_iterations = std::max(options.max_iterations, 1);
    o.step_tolerance = options.step_tolerance;
    Result<SolveSummary> r = Optimize(graph, o);
    if (!r.ok()) return r.status();
    summary.iterations = r->iterations;
    summary.reordered = summary.reanalyzed = true;
    summary.relinearized_factors = graph.num_factors();
    summary.chi2 = r->final_chi2;
    return summary;
  }
  ++updates_since_batch_;

  const std::size_t nv = graph.num_variables();
  const std::size_t first_new = seen_variables_;
  bool structure_changed = nv > seen_variables_;
  for (std::size_t v = seen_variables_; v < nv; ++v) {
    lin_point_[v] = graph.value(static_cast<std::uint32_t>(v));
  }
  if (!structure_changed) {
    for (std::size_t i = seen_factors_; i < graph.num_factors(); ++i) {
      const Factor& f = graph.factor(i);
      std::pair<std::uint32_t, std::uint32_t> block;
      factor_slot_[i] = SlotOf(f);
      if (BlockOf(f, &block) && factor_slot_[i] < 0) structure_changed = true;
    }
  }
  if (structure_changed) {
    GLOSSY_RETURN_IF_ERROR(Extend(graph));  // keeps H and the unchanged columns of L
    summary.reanalyzed = true;
  } else if (graph.num_factors() > seen_factors_) {
    BuildAdjacency(graph);
  }
  for (std::size_t v = 0; v < nv; ++v) flags_[v] = 0;
  for (std::size_t v = first_new; v < nv; ++v) flags_[v] = 1;
  for (std::size_t i = seen_factors_; i < graph.num_factors(); ++i) {
    Relinearize(graph, i);
    const Factor& f = graph.factor(i);
    flags_[f.a] = flags_[f.b] = 1;
  }
  summary.relinearized_factors = graph.num_factors() - seen_factors_;
  seen_factors_ = graph.num_factors();

  bool stale = true;  // delta_ does not yet solve the current linearisation
  for (int iter = 0; iter < std::max(options.max_iterations, 1); ++iter) {
    summary.iterations = iter + 1;
    AssemblePartial(graph);
    GLOSSY_RETURN_IF_ERROR(FactorizeAndSolve(0.0, dirty_.first(num_free_)));
    summary.columns_refactored += last_refactored_;
    // Variables that moved past the threshold get a new linearisation point; the factors on
    // them are relinearised and all their variables flagged for the next assembly.
    for (std::size_t v = 0; v < nv; ++v) flags_[v] = 0;
    bool any = false;
    ++epoch_;
    for (std::uint32_t v = 0; v < nv; ++v) {
      const std::int32_t p = pos_of_var_[v];
      if (p < 0) continue;
      const Vec6& d = delta_[static_cast<std::size_t>(p)];
      if (d.cwiseAbs().maxCoeff() <= options.relinearize_threshold) continue;
      any = true;
      lin_point_[v] = lin_point_[v].Retract(d);
      for (std::uint32_t k = adj_ptr_[v]; k < adj_ptr_[v + 1]; ++k) {
        const std::uint32_t i = adj_factor_[k];
        if (factor_epoch_[i] == epoch_) continue;
        factor_epoch_[i] = epoch_;
        const Factor& f = graph.factor(i);
        flags_[f.a] = flags_[f.b] = 1;
      }
    }
    stale = any;
    if (!any) break;
    // Relinearise after every moved variable has its new point.
    for (std::size_t i = 0; i < graph.num_factors(); ++i) {
      if (factor_epoch_[i] == epoch_) {
        Relinearize(graph, i);
        ++summary.relinearized_factors;
      }
    }
  }
  if (stale) {
    // The iteration budget ran out right after a relinearisation: solve the new system once
    // more so that the estimate does not apply an old step to a moved point.
    AssemblePartial(graph);
    GLOSSY_RETURN_IF_ERROR(FactorizeAndSolve(0.0, dirty_.first(num_free_)));
  }
  // The estimate is the linearisation point moved by the last step.
  ApplyStep(graph, candidate_);
  for (std::uint32_t v = 0; v < graph.num_variables(); ++v) graph.set_value(v, candidate_[v]);
  if (options.compute_chi2) summary.chi2 = graph.Chi2();
  return summary;
}

void PoseGraphSolver::SolveColumns(std::size_t p) {
  for (std::size_t q = 0; q < num_free_; ++q) columns_[q].setZero();
  columns_[p].setIdentity();
  chol_.Solve(columns_.first(num_free_), p);
}

Result<Mat6> PoseGraphSolver::Marginal(std::uint32_t v) {
  if (!factorized_) {
    return Status::Error(ErrorCode::kFailedPrecondition, "solver: no current factorisation");
  }
  if (v >= seen_variables_ || pos_of_var_[v] < 0) {
    return Status::Error(ErrorCode::kInvalidArgument, "solver: variable %u is fixed or unknown", v);
  }
  const auto p = static_cast<std::size_t>(pos_of_var_[v]);
  if (p + 1 == num_free_) {
    // Σ = (L_pp L_ppᵀ)⁻¹ for the last column.
    Mat6 Linv = Mat6::Identity();
    chol_.LDiag(p).triangularView<Eigen::Lower>().solveInPlace(Linv);
    return Mat6(Linv.transpose() * Linv);
  }
  SolveColumns(p);
  return Mat6(0.5 * (columns_[p] + columns_[p].transpose()));
}

Result<Eigen::Matrix<double, 12, 12>> PoseGraphSolver::JointMarginal(std::uint32_t a,
                                                                     std::uint32_t b) {
  if (!factorized_) {
    return Status::Error(ErrorCode::kFailedPrecondition, "solver: no current factorisation");
  }
  for (std::uint32_t v : {a, b}) {
    if (v >= seen_variables_ || pos_of_var_[v] < 0) {
      return Status::Error(ErrorCode::kInvalidArgument, "solver: variable %u is fixed or unknown",
                           v);
    }
  }
  const auto pa = static_cast<std::size_t>(pos_of_var_[a]);
  const auto pb = static_cast<std::size_t>(pos_of_var_[b]);
  Eigen::Matrix<double, 12, 12> joint;
  SolveColumns(pa);
  joint.topLeftCorner<6, 6>() = columns_[pa];
  joint.bottomLeftCorner<6, 6>() = columns_[pb];
  joint.topRightCorner<6, 6>() = columns_[pb].transpose();
  SolveColumns(pb);
  joint.bottomRightCorner<6, 6>() = columns_[pb];
  return Eigen::Matrix<double, 12, 12>(0.5 * (joint + joint.transpose()));
}

}  // namespace glossy::slam
