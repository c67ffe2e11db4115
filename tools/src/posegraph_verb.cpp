// SPDX-License-Identifier: MIT
// glossy posegraph optimize|marginals: batch pose-graph optimisation of g2o files.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "alloc/memory_plan.hpp"
#include "slam/g2o_io.hpp"
#include "slam/solver.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

using slam::PoseGraph;
using slam::PoseGraphSolver;
using slam::SolverOptions;

constexpr const char* kUsage =
    "usage: glossy posegraph optimize IN.g2o [-o OUT.g2o] [--init file|chordal] [--solver gn|lm]\n"
    "                                 [--max-iterations N] [--config FILE] [--set path=value]...\n"
    "       glossy posegraph marginals IN.g2o --pose ID [--solver gn|lm] [--config FILE] ...\n"
    "Optimises from the file's vertices (first vertex fixed) and prints one JSON line.\n"
    "marginals prints the 6 x 6 covariance of vertex ID at the optimum, tangent order\n"
    "[tx ty tz rx ry rz]: world-frame translation, body-frame rotation.\n"
    "The solver's memory is sized from the file (vertices, edges and the factor's exact fill)\n"
    "and refused when it exceeds memory.budget_bytes of the configuration. Every vertex must\n"
    "be linked through edges to the first vertex or a FIX one; a non-finite chi2, step or\n"
    "pose is an error (exit 1, nothing written).\n";

struct Args {
  std::string action, input, output;
  std::string init = "file";
  SolverOptions options;
  bool has_pose = false;
  std::uint64_t pose = 0;
};

int Usage(const std::string& message) { return UsageError("posegraph", message, kUsage); }

// The solver and graph of a g2o file, with their arena.
struct Loaded {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  PoseGraph graph;
  PoseGraphSolver solver;
  std::vector<std::uint64_t> ids;  // the file's vertex ids, by variable
};

// Sizes the arena from the file (the memory plan's arithmetic for a tool) and refuses it over
// the budget; names the file's vertex ids in the solver's errors.
bool Load(const std::string& path, const slam::G2oGraph& g2o, std::uint64_t budget_bytes,
          Loaded& out) {
  const slam::G2oCapacities cap = slam::CapacitiesFor(g2o);
  const slam::PoseGraphSolver::Capacities sc{cap.variables, cap.factors, cap.factor_blocks};
  const std::size_t graph_bytes = slam::PoseGraph::RequiredBytes(cap.variables, cap.factors);
  const std::size_t solver_bytes =
      slam::PoseGraphSolver::RequiredBytes(sc, PoseGraphSolver::Mode::kBatch);
  const std::size_t bytes = graph_bytes + solver_bytes;
  if (bytes > budget_bytes) {
    std::fprintf(stderr,
                 "glossy posegraph: %s: %zu vertices, %zu edges and %zu factor blocks need %zu "
                 "bytes (%s: graph %zu, solver %zu) but memory.budget_bytes is %llu (%s)\n",
                 path.c_str(), cap.variables, cap.factors, cap.factor_blocks, bytes,
                 alloc::FormatBytes(bytes).c_str(), graph_bytes, solver_bytes,
                 static_cast<unsigned long long>(budget_bytes),
                 alloc::FormatBytes(static_cast<std::size_t>(budget_bytes)).c_str());
    return false;
  }
  out.memory.resize(bytes);
  out.arena.Init(out.memory);
  out.ids.reserve(g2o.vertices.size());
  for (const slam::G2oGraph::Vertex& v : g2o.vertices) out.ids.push_back(v.id);
  Status s = out.graph.Init(out.arena, cap.variables, cap.factors);
  if (s.ok()) s = out.solver.Init(out.arena, sc, PoseGraphSolver::Mode::kBatch);
  if (s.ok()) s = slam::BuildPoseGraph(g2o, true, out.graph);
  out.solver.SetVariableNames(out.ids);
  if (!s.ok()) std::fprintf(stderr, "glossy posegraph: %s\n", s.c_str());
  return s.ok();
}

}  // namespace

int RunPosegraph(int argc, char** argv) {
  Args a;
  firmware_app::ConfigArgs cargs;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    std::string error;
    if (cargs.Consume(argc, argv, i, error)) {
      if (!error.empty()) return Usage(error);
      continue;
    }
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    } else if (arg == "-o") {
      const char* v = value("-o");
      if (!v) return Usage("-o needs a file");
      a.output = v;
    } else if (arg == "--init") {
      const char* v = value("--init");
      if (!v || (std::strcmp(v, "file") != 0 && std::strcmp(v, "chordal") != 0)) {
        return Usage("--init takes file or chordal");
      }
      a.init = v;
    } else if (arg == "--solver") {
      const char* v = value("--solver");
      if (v && std::strcmp(v, "gn") == 0) {
        a.options.method = SolverOptions::Method::kGaussNewton;
      } else if (v && std::strcmp(v, "lm") == 0) {
        a.options.method = SolverOptions::Method::kLevenbergMarquardt;
      } else {
        return Usage("--solver takes gn or lm");
      }
    } else if (arg == "--max-iterations") {
      const char* v = value("--max-iterations");
      char* end = nullptr;
      const long n = v ? std::strtol(v, &end, 10) : 0;
      if (!v || *end != '\0' || n < 1 || n > 100000)
        return Usage("--max-iterations takes 1..100000");
      a.options.max_iterations = static_cast<int>(n);
    } else if (arg == "--pose") {
      const char* v = value("--pose");
      char* end = nullptr;
      if (!v || v[0] == '-') return Usage("--pose takes a vertex id");
      a.pose = std::strtoull(v, &end, 10);
      if (*end != '\0') return Usage("--pose takes a vertex id");
      a.has_pose = true;
    } else if (!arg.empty() && arg[0] == '-') {
      return Usage("unknown option '" + arg + "'");
    } else if (a.action.empty()) {
      a.action = arg;
    } else if (a.input.empty()) {
      a.input = arg;
    } else {
      return Usage("unexpected argument '" + arg + "'");
    }
  }
  if (a.action != "optimize" && a.action != "marginals")
    return Usage("expected optimize or marginals");
  if (a.input.empty()) return Usage("expected an input .g2o file");
  if (a.action == "marginals" && !a.has_pose) return Usage("marginals needs --pose ID");

  config::Config config;
  if (!firmware_app::LoadOrReport("glossy posegraph", cargs, config))
    return firmware_app::kExitFailure;

  const auto start = std::chrono::steady_clock::now();
  const Result<slam::G2oGraph> g2o = slam::ReadG2o(a.input);
  if (!g2o.ok()) {
    std::fprintf(stderr, "glossy posegraph: %s\n", g2o.status().c_str());
    return firmware_app::kExitFailure;
  }
  Loaded loaded;
  if (!Load(a.input, *g2o, config.memory.budget_bytes, loaded)) return firmware_app::kExitFailure;
  const auto loaded_at = std::chrono::steady_clock::now();
  if (a.init == "chordal") {
    const Status s = loaded.solver.InitializeChordal(loaded.graph);
    if (!s.ok()) {
      std::fprintf(stderr, "glossy posegraph: %s\n", s.c_str());
      return firmware_app::kExitFailure;
    }
  }
  const Result<slam::SolveSummary> r = loaded.solver.Optimize(loaded.graph, a.options);
  const auto solved_at = std::chrono::steady_clock::now();
  if (!r.ok()) {
    std::fprintf(stderr, "glossy posegraph: %s\n", r.status().c_str());
    return firmware_app::kExitFailure;
  }
  const double solve_s = std::chrono::duration<double>(solved_at - loaded_at).count();
  const double total_s = std::chrono::duration<double>(solved_at - start).count();

  if (a.action == "optimize") {
    if (!a.output.empty()) {
      std::vector<slam::Pose3> poses;
      for (std::uint32_t v = 0; v < loaded.graph.num_variables(); ++v)
        poses.push_back(loaded.graph.value(v));
      const Status s = slam::WriteG2o(a.output, *g2o, poses);
      if (!s.ok()) {
        std::fprintf(stderr, "glossy posegraph: %s\n", s.c_str());
        return firmware_app::kExitFailure;
      }
    }
    std::printf(
        "{\"input\":\"%s\",\"vertices\":%zu,\"edges\":%zu,\"solver\":\"%s\",\"init\":\"%s\","
        "\"initial_chi2\":%.10g,\"final_chi2\":%.10g,\"iterations\":%d,\"converged\":%s,"
        "\"factor_blocks\":%zu,\"solve_seconds\":%.6f,\"total_seconds\":%.6f}\n",
        a.input.c_str(), g2o->vertices.size(), g2o->edges.size(),
        a.options.method == SolverOptions::Method::kGaussNewton ? "gn" : "lm", a.init.c_str(),
        r->initial_chi2, r->final_chi2, r->iterations, r->converged ? "true" : "false",
        r->factor_blocks, solve_s, total_s);
    return firmware_app::kExitOk;
  }

  std::uint32_t var = 0;
  bool found = false;
  for (std::size_t i = 0; i < g2o->vertices.size(); ++i) {
    if (g2o->vertices[i].id == a.pose) {
      var = static_cast<std::uint32_t>(i);
      found = true;
    }
  }
  if (!found) {
    std::fprintf(stderr, "glossy posegraph: %s has no vertex %llu\n", a.input.c_str(),
                 static_cast<unsigned long long>(a.pose));
    return firmware_app::kExitFailure;
  }
  const Result<slam::Mat6> m = loaded.solver.Marginal(var);
  if (!m.ok()) {
    std::fprintf(stderr, "glossy posegraph: vertex %llu: %s\n",
                 static_cast<unsigned long long>(a.pose), m.status().c_str());
    return firmware_app::kExitFailure;
  }
  std::printf(
      "{\"input\":\"%s\",\"pose\":%llu,\"final_chi2\":%.10g,\"order\":\"tx ty tz rx ry rz\","
      "\"covariance\":[",
      a.input.c_str(), static_cast<unsigned long long>(a.pose), r->final_chi2);
  for (int i = 0; i < 6; ++i) {
    std::printf("%s[", i ? "," : "");
    for (int j = 0; j < 6; ++j) std::printf("%s%.10g", j ? "," : "", (*m)(i, j));
    std::printf("]");
  }
  std::printf("]}\n");
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
