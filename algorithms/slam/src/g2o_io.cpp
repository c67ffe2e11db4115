// SPDX-License-Identifier: MIT
#include "slam/g2o_io.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "io/file.hpp"
#include "slam/solver.hpp"

namespace glossy::slam {
namespace {

Status LineError(const std::string& path, std::size_t line, const std::string& what) {
  return Status::Error(ErrorCode::kParseError, "%s:%zu: %s", path.c_str(), line, what.c_str());
}

// Reads `count` finite doubles from `in`; false when fewer are there or one is not finite.
bool ReadNumbers(std::istringstream& in, double* out, int count, std::string* why) {
  for (int i = 0; i < count; ++i) {
    std::string token;
    if (!(in >> token)) {
      *why = "expected " + std::to_string(count) + " numbers, found " + std::to_string(i);
      return false;
    }
    char* end = nullptr;
    out[i] = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0') {
      *why = "'" + token + "' is not a number";
      return false;
    }
    if (!std::isfinite(out[i])) {
      *why = "non-finite value '" + token + "'";
      return false;
    }
  }
  return true;
}

// Reads a vertex id (a non-negative decimal that fits 64 bits).
bool ParseId(const std::string& token, std::uint64_t* id) {
  if (token.empty() || token[0] < '0' || token[0] > '9') return false;
  char* end = nullptr;
  errno = 0;
  *id = std::strtoull(token.c_str(), &end, 10);
  return *end == '\0' && errno != ERANGE;
}

bool ReadId(std::istringstream& in, std::uint64_t* id) {
  std::string token;
  return (in >> token) && ParseId(token, id);
}

Result<Pose3> PoseFrom(const double* v, const std::string& path, std::size_t line) {
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);  // file order: qx qy qz qw
  if (std::abs(q.norm() - 1.0) > 1e-3) {
    return LineError(path, line, "quaternion norm " + std::to_string(q.norm()) + " is not 1");
  }
  return Pose3::FromQuaternion(q, Vec3(v[0], v[1], v[2]));
}

}  // namespace

Result<G2oGraph> ReadG2o(const std::string& path) {
  Result<std::string> file = io::ReadRegularFile(path, io::kMaxPoseGraphFileBytes, "pose-graph");
  if (!file.ok()) return file.status();
  std::istringstream in(std::move(*file));
  G2oGraph g;
  std::unordered_map<std::uint64_t, std::size_t> index;
  std::string text;
  std::size_t line = 0;
  std::vector<std::pair<std::uint64_t, std::size_t>> fixed_lines;  // id, line
  while (std::getline(in, text)) {
    ++line;
    std::istringstream ls(text);
    std::string tag;
    if (!(ls >> tag) || tag[0] == '#') continue;
    std::string why;
    if (tag == "VERTEX_SE3:QUAT") {
      G2oGraph::Vertex v;
      double x[7];
      if (!ReadId(ls, &v.id)) return LineError(path, line, "bad vertex id");
      if (!ReadNumbers(ls, x, 7, &why)) return LineError(path, line, why);
      Result<Pose3> pose = PoseFrom(x, path, line);
      if (!pose.ok()) return pose.status();
      v.pose = *pose;
      if (!index.emplace(v.id, g.vertices.size()).second) {
        return LineError(path, line, "duplicate vertex " + std::to_string(v.id));
      }
      g.vertices.push_back(v);
    } else if (tag == "EDGE_SE3:QUAT") {
      G2oGraph::Edge e;
      e.line = line;
      double x[7], m[21];
      if (!ReadId(ls, &e.from) || !ReadId(ls, &e.to)) return LineError(path, line, "bad edge ids");
      if (e.from == e.to) return LineError(path, line, "edge from a vertex to itself");
      if (!ReadNumbers(ls, x, 7, &why)) return LineError(path, line, why);
      if (!ReadNumbers(ls, m, 21, &why)) return LineError(path, line, "information: " + why);
      Result<Pose3> pose = PoseFrom(x, path, line);
      if (!pose.ok()) return pose.status();
      e.measured = *pose;
      int k = 0;
      for (int r = 0; r < 6; ++r) {
        for (int c = r; c < 6; ++c) e.information(r, c) = e.information(c, r) = m[k++];
      }
      if (Eigen::LLT<Mat6>(e.information).info() != Eigen::Success ||
          Eigen::LLT<Mat6>(e.information).matrixL().toDenseMatrix().diagonal().minCoeff() <= 0) {
        return LineError(path, line, "information matrix is not positive definite");
      }
      g.edges.push_back(e);
    } else if (tag == "FIX") {
      std::string token;
      while (ls >> token) {
        std::uint64_t id;
        if (!ParseId(token, &id))
          return LineError(path, line, "bad vertex id '" + token + "' in FIX");
        fixed_lines.emplace_back(id, line);
      }
    } else {
      return LineError(path, line, "unknown tag '" + tag + "'");
    }
    std::string extra;
    if (tag != "FIX" && (ls >> extra)) {
      return LineError(path, line, "unexpected trailing '" + extra + "'");
    }
  }
  for (const G2oGraph::Edge& e : g.edges) {
    for (std::uint64_t id : {e.from, e.to}) {
      if (index.count(id) == 0) {
        return LineError(path, e.line, "edge to missing vertex " + std::to_string(id));
      }
    }
  }
  for (const auto& [id, fix_line] : fixed_lines) {
    if (index.count(id) == 0) {
      return LineError(path, fix_line, "FIX of missing vertex " + std::to_string(id));
    }
    g.fixed.push_back(id);
  }
  if (g.vertices.empty())
    return Status::Error(ErrorCode::kParseError, "%s: no vertices", path.c_str());
  return g;
}

Status BuildPoseGraph(const G2oGraph& g2o, bool fix_first, PoseGraph& graph) {
  if (graph.num_variables() != 0) {
    return Status::Error(ErrorCode::kFailedPrecondition, "g2o: the pose graph is not empty");
  }
  std::unordered_map<std::uint64_t, std::uint32_t> var;
  for (std::size_t i = 0; i < g2o.vertices.size(); ++i) {
    const G2oGraph::Vertex& v = g2o.vertices[i];
    const bool fixed = (fix_first && i == 0) ||
                       std::find(g2o.fixed.begin(), g2o.fixed.end(), v.id) != g2o.fixed.end();
    Result<std::uint32_t> id = graph.AddVariable(v.pose, fixed);
    if (!id.ok()) return id.status();
    var[v.id] = *id;
  }
  for (const G2oGraph::Edge& e : g2o.edges) {
    Result<Factor> f = MakeBetween(var.at(e.from), var.at(e.to), e.measured, e.information);
    if (!f.ok()) {
      return Status::Error(ErrorCode::kInvalidArgument, "g2o edge of line %zu: %s", e.line,
                           f.status().c_str());
    }
    GLOSSY_RETURN_IF_ERROR(graph.AddFactor(*f));
  }
  return Status::Ok();
}

G2oCapacities CapacitiesFor(const G2oGraph& g2o, std::size_t max_factor_blocks, bool fix_first) {
  G2oCapacities c;
  c.variables = g2o.vertices.size();
  c.factors = g2o.edges.size();
  if (max_factor_blocks != 0) {
    c.factor_blocks = max_factor_blocks;
    return c;
  }
  // The variables and fixed flags as BuildPoseGraph makes them, then the solver's own
  // ordering and symbolic analysis.
  std::unordered_map<std::uint64_t, std::uint32_t> var;
  std::vector<std::uint8_t> fixed(g2o.vertices.size(), 0);
  for (std::size_t i = 0; i < g2o.vertices.size(); ++i) {
    var.emplace(g2o.vertices[i].id, static_cast<std::uint32_t>(i));
  }
  if (fix_first && !fixed.empty()) fixed[0] = 1;
  for (std::uint64_t id : g2o.fixed) {
    const auto it = var.find(id);
    if (it != var.end()) fixed[it->second] = 1;
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  pairs.reserve(g2o.edges.size());
  for (const G2oGraph::Edge& e : g2o.edges) {
    const auto a = var.find(e.from), b = var.find(e.to);
    if (a != var.end() && b != var.end()) pairs.emplace_back(a->second, b->second);
  }
  const Result<std::size_t> blocks =
      PoseGraphSolver::FactorBlocksFor(g2o.vertices.size(), pairs, fixed);
  // A failure here (capacity arithmetic) leaves the bound that always holds: a dense factor.
  const std::size_t n = c.variables;
  c.factor_blocks = blocks.ok() ? *blocks : n * (n - (n > 0 ? 1 : 0)) / 2;
  return c;
}

Status WriteG2o(const std::string& path, const G2oGraph& graph, const std::vector<Pose3>& poses) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return Status::Error(ErrorCode::kIoError, "%s: cannot create", path.c_str());
  auto write_pose = [f](const Pose3& p) {
    const Eigen::Quaterniond q = p.Quaternion();
    std::fprintf(f, " %.17g %.17g %.17g %.17g %.17g %.17g %.17g", p.t.x(), p.t.y(), p.t.z(), q.x(),
                 q.y(), q.z(), q.w());
  };
  for (std::size_t i = 0; i < graph.vertices.size(); ++i) {
    std::fprintf(f, "VERTEX_SE3:QUAT %llu", static_cast<unsigned long long>(graph.vertices[i].id));
    write_pose(poses[i]);
    std::fputc('\n', f);
  }
  for (const G2oGraph::Edge& e : graph.edges) {
    std::fprintf(f, "EDGE_SE3:QUAT %llu %llu", static_cast<unsigned long long>(e.from),
                 static_cast<unsigned long long>(e.to));
    write_pose(e.measured);
    for (int r = 0; r < 6; ++r) {
      for (int c = r; c < 6; ++c) std::fprintf(f, " %.17g", e.information(r, c));
    }
    std::fputc('\n', f);
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    return Status::Error(ErrorCode::kIoError, "%s: write failed", path.c_str());
  }
  return Status::Ok();
}

double SeSyncObjective(const G2oGraph& graph, const std::vector<Pose3>& poses) {
  std::unordered_map<std::uint64_t, std::size_t> index;
  for (std::size_t i = 0; i < graph.vertices.size(); ++i) index[graph.vertices[i].id] = i;
  double f = 0;
  for (const G2oGraph::Edge& e : graph.edges) {
    const Pose3& xi = poses[index[e.from]];
    const Pose3& xj = poses[index[e.to]];
    const double tau = 3.0 / e.information.topLeftCorner<3, 3>().inverse().trace();
    const double kappa = 3.0 / (2.0 * e.information.bottomRightCorner<3, 3>().inverse().trace());
    f += kappa * (xj.R - xi.R * e.measured.R).squaredNorm() +
         tau * (xj.t - xi.t - xi.R * e.measured.t).squaredNorm();
  }
  return f;
}

}  // namespace glossy::slam
