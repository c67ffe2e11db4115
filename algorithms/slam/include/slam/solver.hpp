// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>

#include "alloc/arena.hpp"
#include "alloc/status.hpp"
#include "slam/block_cholesky.hpp"
#include "slam/ordering.hpp"
#include "slam/pose_graph.hpp"

namespace glossy::slam {

/// Batch optimisation settings.
struct SolverOptions {
  enum class Method : std::uint8_t { kGaussNewton, kLevenbergMarquardt };
  Method method = Method::kLevenbergMarquardt;
  int max_iterations = 100;
  double relative_tolerance = 1e-12;  ///< Stop when χ² decreases by less than this fraction.
  double step_tolerance = 1e-10;      ///< Stop when the largest step component is below this.
  double initial_lambda = 1e-6;       ///< Levenberg–Marquardt damping, relative to diag(H).
};

/// What a batch optimisation did.
struct SolveSummary {
  double initial_chi2 = 0;
  double final_chi2 = 0;
  int iterations = 0;
  bool converged = false;
  std::size_t factor_blocks = 0;  ///< Off-diagonal 6 × 6 blocks of L (fill included).
};

/// Incremental update settings (iSAM-style).
struct IncrementalOptions {
  double relinearize_threshold = 1e-6;  ///< Relinearise a variable once its step exceeds this.
  int max_iterations = 10;              ///< Gauss-Newton steps per update at most.
  double step_tolerance = 1e-9;         ///< Step tolerance of the batch steps.
  std::size_t batch_interval = 100;     ///< Reorder and relinearise everything every N updates.
  bool compute_chi2 = false;  ///< Evaluate χ² for the summary (costs a pass over all factors).
};

/// What one incremental update did.
struct UpdateSummary {
  int iterations = 0;
  std::size_t relinearized_factors = 0;
  std::size_t columns_refactored = 0;  ///< Block columns of L recomputed (all iterations).
  bool reordered = false;              ///< A batch step (new ordering, full relinearisation) ran.
  bool reanalyzed = false;             ///< The symbolic factorisation was recomputed.
  double chi2 = 0;                     ///< χ² after the update, when asked for (else 0).
};

/// Sparse Gauss-Newton / Levenberg–Marquardt on the pose graph with a block Cholesky factor,
/// a minimum-degree ordering that keeps the newest variable last, incremental updates and
/// marginal covariances from the factor (no dense inverse). All storage from an arena.
class PoseGraphSolver {
 public:
  struct Capacities {
    std::size_t max_variables = 0;
    std::size_t max_factors = 0;
    std::size_t max_factor_blocks = 0;  ///< Off-diagonal blocks of L, fill included.
  };

  /// kIncremental keeps the buffers that let Update re-analyse without losing values;
  /// kBatch (Optimize, InitializeChordal and Marginal only) needs 576 bytes less per factor
  /// block, and Update refuses to run.
  enum class Mode : std::uint8_t { kIncremental, kBatch };

  PoseGraphSolver() = default;
  PoseGraphSolver(const PoseGraphSolver&) = delete;
  PoseGraphSolver& operator=(const PoseGraphSolver&) = delete;

  /// Arena bytes Init takes.
  static std::size_t RequiredBytes(const Capacities& c, Mode mode = Mode::kIncremental);

  [[nodiscard]] Status Init(alloc::Arena& arena, const Capacities& c,
                            Mode mode = Mode::kIncremental);

  /// The exact number of off-diagonal blocks of L that Optimize (and the batch steps of
  /// Update) will need for a graph of `num_variables` with binary factors on the variable
  /// pairs `pairs` and the variables flagged in `fixed` (size num_variables) held fixed: the
  /// same ordering and symbolic analysis, with O(n + pairs) heap memory (a sizing helper for
  /// tools, so that Capacities::max_factor_blocks can be sized from the input).
  [[nodiscard]] static Result<std::size_t> FactorBlocksFor(
      std::size_t num_variables, std::span<const std::pair<std::uint32_t, std::uint32_t>> pairs,
      std::span<const std::uint8_t> fixed);

  /// Names for the variables in error messages ("vertex <names[v]>" instead of "variable v"),
  /// for example the ids of a g2o file; the span must outlive the solver's use of it.
  void SetVariableNames(std::span<const std::uint64_t> names) { names_ = names; }

  /// Batch optimisation of the whole graph from its current values (which it updates).
  /// Fails, naming the variable, when a free variable is not connected through factors to a
  /// fixed variable or a prior, and when χ², a step or a value is not finite (the graph then
  /// keeps its values from before the call).
  [[nodiscard]] Result<SolveSummary> Optimize(PoseGraph& graph, const SolverOptions& options);

  /// Chordal initialisation for batch problems: rotations from the linear relaxation
  /// min Σ κ‖R_j − R_i R̃_ij‖²_F projected onto SO(3), then translations by linear least squares
  /// with those rotations (between-factors only; weights κ, τ from their information as in
  /// SE-Sync). Fixed variables anchor the solution; a graph without one is refused
  /// (kFailedPrecondition): fix a variable first.
  [[nodiscard]] Status InitializeChordal(PoseGraph& graph);

  /// Incorporates the variables and factors added since the last call and takes Gauss-Newton
  /// steps, relinearising only factors whose variables moved past the threshold (an update
  /// ends when none did). New variables are appended to the elimination order; new structure
  /// (including factors between old variables) is re-analysed keeping the unchanged columns.
  /// The first call, the call after a failed one or after InitializeChordal, and every
  /// `batch_interval`-th call run a batch step (new ordering, full relinearisation) instead.
  [[nodiscard]] Result<UpdateSummary> Update(PoseGraph& graph, const IncrementalOptions& options);

  /// Marginal covariance (6 × 6, tangent order [δt; δφ]) of variable `v` at the last
  /// factorisation. O(1) for the newest variable (the factor's last block), otherwise one
  /// sparse solve against the factor.
  [[nodiscard]] Result<Mat6> Marginal(std::uint32_t v);

  /// Joint marginal covariance of two variables, [[Σ_aa, Σ_ab], [Σ_ba, Σ_bb]].
  [[nodiscard]] Result<Eigen::Matrix<double, 12, 12>> JointMarginal(std::uint32_t a,
                                                                    std::uint32_t b);

  /// Position of variable v in the elimination order (-1 when fixed or unknown).
  [[nodiscard]] std::int32_t Position(std::uint32_t v) const;

  /// The factor (for inspection and benchmarks).
  [[nodiscard]] const BlockCholesky& factor() const { return chol_; }

 private:
  Result<UpdateSummary> UpdateImpl(PoseGraph& graph, const IncrementalOptions& options);
  // Orders the free variables (newest last), analyses the pattern, maps factors to blocks.
  Status Reorder(const PoseGraph& graph);
  // Appends new free variables to the current order and re-analyses.
  Status Extend(const PoseGraph& graph);
  Status Analyze(const PoseGraph& graph, bool keep);
  // A variable as errors name it ("vertex 17" or "variable 3").
  struct VariableName {
    char text[40];
  };
  VariableName NameOf(std::uint32_t v) const;
  // Refuses a graph with a free variable that no chain of factors links to a fixed variable
  // or a prior (the system would be singular there).
  Status CheckAnchored(const PoseGraph& graph);
  // Refuses non-finite values (the first variable that has one is named).
  Status CheckFinite(std::span<const Pose3> values, std::size_t n, const char* what) const;
  // The (row, column) block of a binary factor between free variables; false otherwise.
  bool BlockOf(const Factor& f, std::pair<std::uint32_t, std::uint32_t>* block) const;
  // That block's slot in the factor's pattern, -1 when it has none (or no block).
  std::int64_t SlotOf(const Factor& f) const;
  // Rebuilds H and b where variables flagged in flags_ are involved; marks the columns whose
  // blocks changed in dirty_.
  void AssemblePartial(const PoseGraph& graph);
  // Linearises factor f at the linearisation points into lin_[f].
  void Relinearize(const PoseGraph& graph, std::size_t f);
  // H and b from the stored linearisations.
  void Assemble(const PoseGraph& graph);
  // One factorisation (partial when `dirty` flags columns) and solve; delta_ holds the step
  // per position. Clears `dirty`.
  Status FactorizeAndSolve(double lambda, std::span<std::uint8_t> dirty = {});
  // Variable → factor adjacency for partial assembly.
  void BuildAdjacency(const PoseGraph& graph);
  // Values of the linearisation points moved by delta_ (into `out`).
  void ApplyStep(const PoseGraph& graph, std::span<Pose3> out) const;
  double MaxStep() const;
  // columns_ = H⁻¹ E_p: the 6 columns of the inverse for position p (block q = Σ_qp).
  void SolveColumns(std::size_t p);

  Capacities cap_;
  Mode mode_ = Mode::kIncremental;
  std::span<const std::uint64_t> names_;
  std::span<std::uint32_t> component_;
  std::span<std::uint8_t> anchored_;
  BlockCholesky chol_;
  MinimumDegreeOrdering ordering_;
  std::span<std::int32_t> pos_of_var_;
  std::span<std::uint32_t> var_of_pos_;
  std::span<std::uint8_t> flags_, dirty_;
  std::span<std::uint32_t> adj_ptr_, adj_factor_, factor_epoch_;
  std::uint32_t epoch_ = 0;
  std::span<std::pair<std::uint32_t, std::uint32_t>> pairs_;
  std::span<std::int64_t> factor_slot_;
  std::span<Linearization> lin_;
  std::span<Pose3> lin_point_, candidate_;
  std::span<Vec6> rhs_, delta_;
  std::span<Mat6> columns_;
  std::size_t num_free_ = 0;
  std::size_t last_refactored_ = 0;
  std::size_t seen_variables_ = 0;
  std::size_t seen_factors_ = 0;
  std::size_t updates_since_batch_ = 0;
  bool factorized_ = false;
};

}  // namespace glossy::slam
