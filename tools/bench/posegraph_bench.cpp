// SPDX-License-Identifier: MIT
// posegraph/ benchmarks: batch solves of the public benchmarks, incremental updates of
// submap-sized graphs, Σ_r recovery and virtual-odometry propagation.
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "geometry/projections.hpp"
#include "slam/g2o_io.hpp"
#include "slam/solver.hpp"
#include "slam/uncertainty.hpp"

#ifdef GLOSSY_BENCH_CERES
#include "ceres_pose_graph.hpp"
#endif

namespace glossy::slam {
namespace {

std::string DataPath(const char* name) {
  const std::filesystem::path p =
      std::filesystem::path(GLOSSY_SHARED_DATA_DIR) / "posegraphs" / name;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

// A graph with its solver and arena.
struct Problem {
  explicit Problem(std::size_t vars, std::size_t factors, std::size_t blocks) {
    const PoseGraphSolver::Capacities c{vars, factors, blocks};
    memory.resize(PoseGraph::RequiredBytes(vars, factors) + PoseGraphSolver::RequiredBytes(c));
    arena.Init(memory);
    ok = graph.Init(arena, vars, factors).ok() && solver.Init(arena, c).ok();
  }
  std::vector<std::byte> memory;
  alloc::Arena arena;
  PoseGraph graph;
  PoseGraphSolver solver;
  bool ok = false;
};

// A public benchmark file loaded into a Problem; nullptr (and the benchmark skipped) when the
// data is absent or bad.
std::unique_ptr<Problem> LoadBenchmark(benchmark::State& state, const char* file, G2oGraph* out) {
  const std::string path = DataPath(file);
  if (path.empty()) {
    state.SkipWithError("../shared/data/posegraphs is absent");
    return nullptr;
  }
  Result<G2oGraph> g2o = ReadG2o(path);
  if (!g2o.ok()) {
    state.SkipWithError(g2o.status().c_str());
    return nullptr;
  }
  const G2oCapacities cap = CapacitiesFor(*g2o);
  auto p = std::make_unique<Problem>(cap.variables, cap.factors, cap.factor_blocks);
  if (!p->ok || !BuildPoseGraph(*g2o, true, p->graph).ok()) {
    state.SkipWithError("set-up failed");
    return nullptr;
  }
  *out = std::move(g2o).value();
  return p;
}

// Batch LM from the file's vertices (first pose fixed), as `glossy posegraph optimize`.
void BatchG2o(benchmark::State& state, const char* file) {
  G2oGraph g2o;
  std::unique_ptr<Problem> problem = LoadBenchmark(state, file, &g2o);
  if (!problem) return;
  Problem& p = *problem;
  std::vector<Pose3> start;
  for (std::uint32_t v = 0; v < p.graph.num_variables(); ++v) start.push_back(p.graph.value(v));
  double chi2 = 0;
  int iterations = 0;
  for (auto _ : state) {
    for (std::uint32_t v = 0; v < p.graph.num_variables(); ++v) p.graph.set_value(v, start[v]);
    const Result<SolveSummary> r = p.solver.Optimize(p.graph, {});
    if (!r.ok()) {
      state.SkipWithError(r.status().c_str());
      return;
    }
    chi2 = r->final_chi2;
    iterations = r->iterations;
  }
  state.counters["chi2"] = chi2;
  state.counters["iterations"] = iterations;
}
BENCHMARK_CAPTURE(BatchG2o, sphere2500, "sphere2500.g2o")
    ->Name("posegraph/batch_sphere2500")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BatchG2o, garage, "parking-garage.g2o")
    ->Name("posegraph/batch_garage")
    ->Unit(benchmark::kMillisecond);

// A submap-sized mission graph: each node has an XYH odometry and a ZPR factor (plus the prior
// on the first), and every 5th node a loop closure to an earlier node nearby, so about 3 factors
// per node.
class MissionGraph {
 public:
  explicit MissionGraph(std::size_t capacity)
      : p_(capacity, 4 * capacity + 8, 60 * capacity + 64), rng_(7) {}

  bool ok() const { return p_.ok; }
  PoseGraph& graph() { return p_.graph; }
  PoseGraphSolver& solver() { return p_.solver; }

  // Adds the next node and its factors (not solved).
  bool AddNode() {
    const std::size_t i = p_.graph.num_variables();
    // The vehicle sweeps a 10 m tank in lanes: positions repeat, which gives loop closures.
    const double s = 0.4 * static_cast<double>(i);
    const Pose3 truth{geometry::FromEulerZYX(0, 0, 0.3 * std::sin(0.05 * s)),
                      Vec3(4 * std::sin(0.1 * s), 4 * std::cos(0.13 * s), 1.5)};
    const Pose3 guess = i == 0 ? truth : p_.graph.value(static_cast<std::uint32_t>(i - 1));
    if (!p_.graph.AddVariable(guess).ok()) return false;
    const auto v = static_cast<std::uint32_t>(i);
    const Vec3 psi(4.14e-3, 4.14e-3, 2.7e-5), phi(1e-5, 1e-8, 1e-8);
    bool ok = p_.graph.AddFactor(*MakeAbsoluteZPR(v, geometry::AbsoluteZPR(truth), phi)).ok();
    if (i == 0) {
      Vec6 var;
      var << 1e-6, 1e-6, 1e-6, 1e-8, 1e-8, 1e-8;
      ok = ok && p_.graph.AddFactor(*MakePrior(0, truth, var)).ok();
    } else {
      std::normal_distribution<double> n(0, 0.05);
      Vec3 u = geometry::RelativeXYH(truths_.back(), truth) + Vec3(n(rng_), n(rng_), 0.1 * n(rng_));
      ok = ok && p_.graph.AddFactor(*MakeOdometryXYH(v - 1, v, u, psi)).ok();
    }
    if (i >= 10 && i % 5 == 0) {
      // Closest earlier node at least 10 nodes back.
      std::size_t best = 0;
      double best_d = 1e9;
      for (std::size_t j = 0; j + 10 < i; ++j) {
        const double d = (truths_[j].t - truth.t).norm();
        if (d < best_d) best_d = d, best = j;
      }
      const Vec3 l = geometry::RelativeXYH(truths_[best], truth);
      ok = ok && p_.graph
                     .AddFactor(*MakeLoopXYH(static_cast<std::uint32_t>(best), v, l,
                                             Mat3(Vec3(1e-3, 1e-3, 1e-4).asDiagonal())))
                     .ok();
    }
    truths_.push_back(truth);
    return ok;
  }

 private:
  Problem p_;
  std::mt19937 rng_;
  std::vector<Pose3> truths_;
};

// One incremental update (a new submap node with its factors) plus Σ_r of the new node, on a
// graph of N nodes. The graph grows by one node per iteration (iterations are capped).
void IncrementalUpdate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  constexpr std::size_t kIterations = 50;
  MissionGraph m(n + kIterations + 1);
  IncrementalOptions o;
  o.relinearize_threshold = 1e-3;
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.AddNode() || !m.solver().Update(m.graph(), o).ok()) {
      state.SkipWithError("set-up failed");
      return;
    }
  }
  double d_opt = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const bool added = m.AddNode();
    state.ResumeTiming();
    const Result<UpdateSummary> u = m.solver().Update(m.graph(), o);
    const auto r = static_cast<std::uint32_t>(m.graph().num_variables() - 1);
    const Result<Mat6> sigma = m.solver().Marginal(r);
    if (!added || !u.ok() || !sigma.ok()) {
      state.SkipWithError("update failed");
      return;
    }
    d_opt = DOptimality(WorldXYHCovariance(m.graph().value(r), *sigma));
  }
  state.counters["d_opt"] = d_opt;
  state.counters["nodes"] = static_cast<double>(m.graph().num_variables());
}
BENCHMARK(IncrementalUpdate)
    ->Name("posegraph/incremental_update_plus_sigma_r")
    ->Arg(50)
    ->Arg(200)
    ->Arg(1000)
    ->Iterations(50)
    ->Unit(benchmark::kMicrosecond);

// Σ_r alone on a 1000-node graph: the newest pose (O(1)) and an old one (a sparse solve).
void SigmaR(benchmark::State& state) {
  const bool newest = state.range(0) == 1;
  MissionGraph m(1001);
  IncrementalOptions o;
  o.relinearize_threshold = 1e-3;
  for (std::size_t i = 0; i < 1000; ++i) {
    if (!m.AddNode() || !m.solver().Update(m.graph(), o).ok()) {
      state.SkipWithError("set-up failed");
      return;
    }
  }
  const std::uint32_t v = newest ? 999 : 100;
  for (auto _ : state) {
    const Result<Mat6> sigma = m.solver().Marginal(v);
    benchmark::DoNotOptimize(sigma.ok());
  }
}
BENCHMARK(SigmaR)
    ->Name("posegraph/marginal_1000_nodes")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMicrosecond);

// Virtual odometry along a 20-node path.
void VirtualOdometry20(benchmark::State& state) {
  VirtualOdometryModel model;
  model.odometry_xyh_variance = Vec3(4.14e-3, 4.14e-3, 2.7e-5);
  model.absolute_zpr_variance = Vec3(1e-5, 1e-8, 1e-8);
  std::vector<Pose3> path(20);
  for (std::size_t i = 0; i < 20; ++i) {
    path[i] = Pose3{geometry::FromEulerZYX(0, 0, 0.1 * static_cast<double>(i)),
                    Vec3(0.7 * static_cast<double>(i), 0.2 * static_cast<double>(i), 1.5)};
  }
  const Mat6 sigma = 1e-3 * Mat6::Identity();
  for (auto _ : state) {
    const Result<VirtualOdometryResult> r =
        PropagateVirtualOdometry(Pose3::Identity(), sigma, path, model);
    benchmark::DoNotOptimize(r.ok());
  }
}
BENCHMARK(VirtualOdometry20)
    ->Name("posegraph/virtual_odometry_20_nodes")
    ->Unit(benchmark::kMicrosecond);

#ifdef GLOSSY_BENCH_CERES
// Ceres (SPARSE_NORMAL_CHOLESKY, the pose_graph_3d formulation) and Glossy on the same problem
// from the same start in the same run; reports both times and their ratio.
void VersusCeres(benchmark::State& state, const char* file) {
  G2oGraph g2o;
  std::unique_ptr<Problem> problem = LoadBenchmark(state, file, &g2o);
  if (!problem) return;
  Problem& p = *problem;
  std::vector<Pose3> start;
  for (std::uint32_t v = 0; v < p.graph.num_variables(); ++v) start.push_back(p.graph.value(v));
  double glossy_s = 0, ceres_s = 0, glossy_chi2 = 0, ceres_chi2 = 0;
  for (auto _ : state) {
    for (std::uint32_t v = 0; v < p.graph.num_variables(); ++v) p.graph.set_value(v, start[v]);
    auto t0 = std::chrono::steady_clock::now();
    const Result<SolveSummary> r = p.solver.Optimize(p.graph, {});
    auto t1 = std::chrono::steady_clock::now();
    const bench::CeresResult c = bench::SolveWithCeres(g2o);
    glossy_s = std::chrono::duration<double>(t1 - t0).count();
    ceres_s = c.seconds;
    glossy_chi2 = r.ok() ? r->final_chi2 : -1;
    ceres_chi2 = c.chi2;
  }
  state.counters["glossy_s"] = glossy_s;
  state.counters["ceres_s"] = ceres_s;
  state.counters["ceres_over_glossy"] = ceres_s / glossy_s;
  state.counters["glossy_chi2"] = glossy_chi2;
  state.counters["ceres_chi2"] = ceres_chi2;
}
BENCHMARK_CAPTURE(VersusCeres, sphere2500, "sphere2500.g2o")
    ->Name("posegraph/versus_ceres_sphere2500")
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(VersusCeres, garage, "parking-garage.g2o")
    ->Name("posegraph/versus_ceres_garage")
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);
#endif

}  // namespace
}  // namespace glossy::slam
