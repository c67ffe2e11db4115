// SPDX-License-Identifier: MIT
#include "tools/eval.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <tuple>
#include <utility>

#include "firmware_app/append_format.hpp"
#include "firmware_app/number_option.hpp"
#include "io/file.hpp"
#include "io/json.hpp"

namespace glossy::tools::eval {
namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr std::array<MetricInfo, kMetricCount> kInfo = {{
    {"submaps", "/submaps", "submaps", true},
    {"c2c_mean_m", "/cloud_to_cloud/mean_m", "C2C mean (m)", false},
    {"c2c_median_m", "/cloud_to_cloud/median_m", "C2C median (m)", false},
    {"c2c_p95_m", "/cloud_to_cloud/p95_m", "C2C p95 (m)", false},
    {"loops_accepted", "/loop_closures/accepted", "loop closures", true},
    {"loops_wrong", "/loop_closures/wrong", "wrong closures", true},
    {"u_r_final", "/u_r/final", "U_r final", false},
    {"u_r_mean", "/u_r/mean", "U_r mean", false},
    {"observed_fraction", "/map/observed_fraction", "observed fraction", false},
    {"ate_rmse_m", "/ate_rmse_m", "ATE RMSE (m)", false},
    {"distance_m", "/distance_m", "distance (m)", false},
    {"revisits", "/revisits", "revisits", true},
    {"collisions", "/collisions", "collisions", true},
}};

// The metrics of the paired differences (Table I's comparison of ours with each baseline).
constexpr std::array<Metric, 3> kPaired = {Metric::kC2cMean, Metric::kLoopsAccepted,
                                           Metric::kObservedFraction};

constexpr std::size_t kFixedColumns = 5;  // world, method, seed, status, end

using firmware_app::AppendFormat;

std::string Quoted(std::string_view text) {
  std::string out(1, '\'');  // not "'" + …: GCC 12 warns -Wrestrict falsely on it
  out += io::Abbreviate(text, 40);
  out += '\'';
  return out;
}

// The value at a JSON pointer of fixed, well-formed object keys ("/a/b"), or nullptr.
const json* Lookup(const json& root, std::string_view pointer) {
  const json* node = &root;
  std::size_t at = 0;
  while (at < pointer.size()) {
    const std::size_t next = std::min(pointer.find('/', at + 1), pointer.size());
    const std::string key(pointer.substr(at + 1, next - at - 1));
    if (!node->is_object()) return nullptr;
    const auto it = node->find(key);
    if (it == node->end()) return nullptr;
    node = &*it;
    at = next;
  }
  return node;
}

Result<double> Number(const json& root, const char* pointer, const std::string& source) {
  const json* v = Lookup(root, pointer);
  if (v == nullptr) {
    return Status::Error(ErrorCode::kParseError, "%s: %s is missing", source.c_str(), pointer);
  }
  if (v->is_null()) {
    return Status::Error(ErrorCode::kParseError, "%s: %s is null (not a finite number)",
                         source.c_str(), pointer);
  }
  if (!v->is_number()) {
    return Status::Error(ErrorCode::kParseError, "%s: %s is %s, not a number", source.c_str(),
                         pointer, v->type_name());
  }
  return v->get<double>();
}

// Parses the whole of `text` as a finite double.
bool ParseDouble(const std::string& text, double& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(out);
}

bool ParseU64(std::string_view text, std::uint64_t& out) {
  if (text.empty()) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size();
}

std::vector<std::string_view> Split(std::string_view text, char sep) {
  std::vector<std::string_view> out;
  std::size_t at = 0;
  for (;;) {
    const std::size_t next = text.find(sep, at);
    if (next == std::string_view::npos) {
      out.push_back(text.substr(at));
      return out;
    }
    out.push_back(text.substr(at, next - at));
    at = next + 1;
  }
}

std::string FormatValue(Metric m, double v) {
  char b[40];
  if (Info(m).integer) {
    std::snprintf(b, sizeof b, "%.0f", v);
  } else {
    std::snprintf(b, sizeof b, "%.9g", v);
  }
  return b;
}

// "0.1063 ± 0.012" (mean %.4g, sd %.2g); "—" without values, no sd for one value.
std::string MeanSdCell(std::span<const double> x) {
  if (x.empty()) return "—";
  std::string out;
  AppendFormat(out, "%.4g ± ", Mean(x));
  if (x.size() < 2) {
    out += "—";
  } else {
    AppendFormat(out, "%.2g", SampleSd(x));
  }
  return out;
}

std::string PairedCell(const PairedCi& ci) {
  if (ci.n == 0) return "—";
  std::string out;
  AppendFormat(out, "%.4g", ci.mean);
  if (ci.n < 2) {
    out += " (no interval)";
  } else {
    AppendFormat(out, " [%.4g, %.4g]", ci.lo, ci.hi);
  }
  return out;
}

// `v` as %.6g (with its sign when `sign`), or "-" when it is not finite (no successful run).
std::string Shown(double v, bool sign) {
  if (!std::isfinite(v)) return "-";
  char b[40];
  if (sign) {
    std::snprintf(b, sizeof b, "%+.6g", v);
  } else {
    std::snprintf(b, sizeof b, "%.6g", v);
  }
  return b;
}

// Continued fraction of the incomplete beta function (modified Lentz), for x < (a+1)/(a+b+2).
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-16;
  const double qab = a + b, qap = a + 1, qam = a - 1;
  double c = 1, d = 1 - qab * x / qap;
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double h = d;
  for (int k = 1; k <= 10000; ++k) {
    const double m = k, m2 = 2 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1 + aa * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1 + aa * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double step = d * c;
    h *= step;
    if (std::fabs(step - 1) < kEps) break;
  }
  return h;
}

// The regularised incomplete beta function I_x(a, b).
double RegularisedBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1 - front * BetaContinuedFraction(b, a, 1 - x) / b;
}

// P(T > t) for t ≥ 0, T ~ Student's t with `dof` degrees of freedom.
double UpperTail(double t, double dof) {
  return 0.5 * RegularisedBeta(dof / 2, 0.5, dof / (dof + t * t));
}

struct Key {
  std::string world, method;
  std::uint64_t seed;
  bool operator<(const Key& o) const {
    return std::tie(world, method, seed) < std::tie(o.world, o.method, o.seed);
  }
};

}  // namespace

const MetricInfo& Info(Metric m) noexcept { return kInfo[static_cast<std::size_t>(m)]; }

std::string RunName(std::string_view world, std::string_view method, std::uint64_t seed) {
  std::string out(world);
  out += '-';
  out += method;
  out += '-';
  out += std::to_string(seed);
  return out;
}

Result<std::vector<std::string>> SplitList(std::string_view option, std::string_view text) {
  std::vector<std::string> out;
  for (std::string_view item : Split(text, ',')) {
    if (item.empty()) {
      return Status::Error(ErrorCode::kInvalidArgument, "%.*s: empty item in %s",
                           static_cast<int>(option.size()), option.data(), Quoted(text).c_str());
    }
    out.emplace_back(item);
  }
  return out;
}

Result<std::vector<std::string>> ParseMethods(std::string_view text) {
  Result<std::vector<std::string>> list = SplitList("--methods", text);
  if (!list.ok()) return list.status();
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string& m = (*list)[i];
    if (std::find(kMethods.begin(), kMethods.end(), m) == kMethods.end()) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "--methods: unknown method %s (ours, no_revisit, random_revisit or "
                           "dead_reckoning)",
                           Quoted(m).c_str());
    }
    if (std::find(list->begin(), list->begin() + static_cast<std::ptrdiff_t>(i), m) !=
        list->begin() + static_cast<std::ptrdiff_t>(i)) {
      return Status::Error(ErrorCode::kInvalidArgument, "--methods: %s is given twice",
                           Quoted(m).c_str());
    }
  }
  return list;
}

Result<std::vector<std::uint64_t>> ParseSeeds(std::string_view text) {
  Result<std::vector<std::string>> items = SplitList("--seeds", text);
  if (!items.ok()) return items.status();
  // hal.seed's range.
  const firmware_app::OptionRange<std::uint64_t> range{
      0, static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())};
  const char* noun = "a seed (non-negative integer)";
  std::vector<std::uint64_t> seeds;
  for (const std::string& item : *items) {
    const std::size_t dash = item.find('-', 1);  // a leading '-' is a sign: refused below
    if (dash == std::string::npos) {
      const Result<std::uint64_t> s =
          firmware_app::ParseOption("--seeds", item.c_str(), range, noun);
      if (!s.ok()) return s.status();
      seeds.push_back(*s);
    } else {
      const std::string first = item.substr(0, dash), last = item.substr(dash + 1);
      const Result<std::uint64_t> a =
          firmware_app::ParseOption("--seeds", first.c_str(), range, noun);
      if (!a.ok()) return a.status();
      const Result<std::uint64_t> b =
          firmware_app::ParseOption("--seeds", last.c_str(), range, noun);
      if (!b.ok()) return b.status();
      if (*b < *a) {
        return Status::Error(ErrorCode::kInvalidArgument,
                             "--seeds: the range %s runs backwards (write A-B with A <= B)",
                             Quoted(item).c_str());
      }
      if (*b - *a >= kMaxSeeds) {
        return Status::Error(ErrorCode::kInvalidArgument, "--seeds: %s is more than %zu seeds",
                             Quoted(item).c_str(), kMaxSeeds);
      }
      for (std::uint64_t s = *a; s <= *b; ++s) seeds.push_back(s);
    }
    if (seeds.size() > kMaxSeeds) {
      return Status::Error(ErrorCode::kInvalidArgument, "--seeds: %s is more than %zu seeds",
                           Quoted(text).c_str(), kMaxSeeds);
    }
  }
  std::sort(seeds.begin(), seeds.end());
  const auto twice = std::adjacent_find(seeds.begin(), seeds.end());
  if (twice != seeds.end()) {
    return Status::Error(ErrorCode::kInvalidArgument, "--seeds: seed %llu is given twice in %s",
                         static_cast<unsigned long long>(*twice), Quoted(text).c_str());
  }
  return seeds;
}

double Mean(std::span<const double> x) noexcept {
  if (x.empty()) return kNaN;
  double sum = 0;
  for (double v : x) sum += v;
  return sum / static_cast<double>(x.size());
}

double SampleSd(std::span<const double> x) noexcept {
  if (x.size() < 2) return kNaN;
  const double mean = Mean(x);
  double sum = 0;
  for (double v : x) sum += (v - mean) * (v - mean);
  return std::sqrt(sum / static_cast<double>(x.size() - 1));
}

double StudentTQuantile(double p, double dof) noexcept {
  if (!(p > 0 && p < 1) || !(dof > 0)) return kNaN;
  if (p == 0.5) return 0;
  if (p < 0.5) return -StudentTQuantile(1 - p, dof);
  if (dof == 1) return std::tan(std::numbers::pi * (p - 0.5));
  if (dof == 2) return (2 * p - 1) / std::sqrt(2 * p * (1 - p));
  // The root of P(T > t) = 1 − p, which decreases in t: bracket it, then bisect.
  const double q = 1 - p;
  double lo = 0, hi = 1;
  while (UpperTail(hi, dof) > q && hi < 1e300) {
    lo = hi;
    hi *= 2;
  }
  for (int k = 0; k < 400 && hi - lo > 1e-13 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (UpperTail(mid, dof) > q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

PairedCi PairedDifference(std::span<const double> a, std::span<const double> b) {
  PairedCi ci;
  const std::size_t n = std::min(a.size(), b.size());
  std::vector<double> d(n);
  for (std::size_t i = 0; i < n; ++i) d[i] = a[i] - b[i];
  ci.n = n;
  ci.mean = Mean(d);
  ci.sd = SampleSd(d);
  if (n < 2) {
    ci.lo = ci.hi = kNaN;
    return ci;
  }
  const double half = StudentTQuantile(0.975, static_cast<double>(n - 1)) * ci.sd /
                      std::sqrt(static_cast<double>(n));
  ci.lo = ci.mean - half;
  ci.hi = ci.mean + half;
  return ci;
}

Result<RunMetrics> ParseMetrics(std::string_view text, const std::string& source) {
  Result<json> parsed = io::ParseJson(text, source);
  if (!parsed.ok()) return parsed.status();
  const json& j = *parsed;
  if (!j.is_object()) {
    return Status::Error(ErrorCode::kParseError, "%s: not a JSON object", source.c_str());
  }
  RunMetrics m;
  for (const char* key : {"/method", "/world"}) {
    const json* v = Lookup(j, key);
    if (v == nullptr || !v->is_string()) {
      return Status::Error(ErrorCode::kParseError, "%s: %s is missing or not a string",
                           source.c_str(), key);
    }
    (key[1] == 'm' ? m.method : m.world) = v->get<std::string>();
  }
  const json* seed = Lookup(j, "/seed");
  if (seed == nullptr || !seed->is_number_unsigned()) {
    return Status::Error(ErrorCode::kParseError,
                         "%s: /seed is missing or not a non-negative integer", source.c_str());
  }
  m.seed = seed->get<std::uint64_t>();
  for (std::size_t k = 0; k < kMetricCount; ++k) {
    Result<double> v = Number(j, kInfo[k].pointer, source);
    if (!v.ok()) return v.status();
    m.v[k] = *v;
  }
  const json* end = Lookup(j, "/end");
  if (end == nullptr || !end->is_string()) {
    return Status::Error(ErrorCode::kParseError, "%s: /end is missing or not a string",
                         source.c_str());
  }
  m.end = end->get<std::string>();
  const json* history = Lookup(j, "/u_r/history");
  if (history == nullptr || !history->is_array()) {
    return Status::Error(ErrorCode::kParseError, "%s: /u_r/history is missing or not an array",
                         source.c_str());
  }
  for (std::size_t i = 0; i < history->size(); ++i) {
    const json& h = (*history)[i];
    if (h.is_null()) {
      m.u_r_history.push_back(kNaN);  // not finite: left out of the means
    } else if (h.is_number()) {
      m.u_r_history.push_back(h.get<double>());
    } else {
      return Status::Error(ErrorCode::kParseError, "%s: /u_r/history/%zu is %s, not a number",
                           source.c_str(), i, h.type_name());
    }
  }
  const json* voxels = Lookup(j, "/map/voxels");
  if (voxels == nullptr || !voxels->is_number_unsigned()) {
    return Status::Error(ErrorCode::kParseError,
                         "%s: /map/voxels is missing or not a non-negative integer",
                         source.c_str());
  }
  m.map_voxels = voxels->get<std::uint64_t>();
  return m;
}

Status CheckRunIdentity(const RunMetrics& m, const std::string& source, std::string_view world,
                        std::string_view method, std::uint64_t seed) {
  if (m.method != method) {
    return Status::Error(ErrorCode::kFailedPrecondition, "%s: /method is %s, not the run's %s",
                         source.c_str(), Quoted(m.method).c_str(), Quoted(method).c_str());
  }
  if (m.world != world) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "%s: /world is %s, not the run's %s (the world file's name)",
                         source.c_str(), Quoted(m.world).c_str(), Quoted(world).c_str());
  }
  if (m.seed != seed) {
    return Status::Error(ErrorCode::kFailedPrecondition, "%s: /seed is %llu, not the run's %llu",
                         source.c_str(), static_cast<unsigned long long>(m.seed),
                         static_cast<unsigned long long>(seed));
  }
  return Status::Ok();
}

Result<std::vector<SubmapPoint>> ParseSubmapEvents(std::string_view text,
                                                   const std::string& source) {
  std::vector<SubmapPoint> out;
  std::size_t line_no = 0;
  for (std::string_view line : Split(text, '\n')) {
    ++line_no;
    if (line.find("\"event\":\"submap\"") == std::string_view::npos) continue;
    const std::string where = source + ":" + std::to_string(line_no);
    Result<json> parsed = io::ParseJson(line, where);
    if (!parsed.ok()) return parsed.status();
    const json& j = *parsed;
    const json* ev = Lookup(j, "/event");
    if (ev == nullptr || !ev->is_string() || ev->get<std::string>() != "submap") continue;
    SubmapPoint p;
    const std::pair<const char*, std::uint64_t*> fields[] = {{"submap", &p.submap},
                                                             {"loop_accepted", &p.loop_accepted},
                                                             {"known_voxels", &p.known_voxels}};
    for (const auto& [name, target] : fields) {
      const auto it = j.find(name);
      if (it == j.end() || !it->is_number_unsigned()) {
        return Status::Error(ErrorCode::kParseError,
                             "%s: submap event: \"%s\" is missing or not a non-negative integer",
                             where.c_str(), name);
      }
      *target = it->get<std::uint64_t>();
    }
    out.push_back(p);
  }
  return out;
}

std::string ResultsCsvHeader() {
  std::string h = "world,method,seed,status,end";
  for (const MetricInfo& i : kInfo) {
    h += ',';
    h += i.column;
  }
  h += '\n';
  return h;
}

std::string FormatResultsCsv(std::span<const RunRow> rows) {
  std::string out = ResultsCsvHeader();
  for (const RunRow& r : rows) {
    out += r.world;
    out += ',';
    out += r.method;
    out += ',';
    out += std::to_string(r.seed);
    out += r.ok ? ",ok," : ",failed,";
    if (r.ok) out += r.metrics.end;
    for (std::size_t k = 0; k < kMetricCount; ++k) {
      out += ',';
      if (r.ok) out += FormatValue(static_cast<Metric>(k), r.metrics.v[k]);
    }
    out += '\n';
  }
  return out;
}

Result<std::vector<RunRow>> ParseResultsCsv(std::string_view text, const std::string& source) {
  std::vector<std::string_view> lines = Split(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();  // the final newline
  std::string header = ResultsCsvHeader();
  header.pop_back();
  if (lines.empty() || lines[0] != header) {
    return Status::Error(ErrorCode::kParseError,
                         "%s:1: not a glossy eval results.csv (the header is %s)", source.c_str(),
                         Quoted(lines.empty() ? std::string_view() : lines[0]).c_str());
  }
  std::vector<RunRow> rows;
  std::set<Key> seen;
  for (std::size_t n = 1; n < lines.size(); ++n) {
    const std::size_t line_no = n + 1;
    const std::vector<std::string_view> f = Split(lines[n], ',');
    if (f.size() != kFixedColumns + kMetricCount) {
      return Status::Error(ErrorCode::kParseError, "%s:%zu: %zu fields, expected %zu",
                           source.c_str(), line_no, f.size(), kFixedColumns + kMetricCount);
    }
    RunRow r;
    r.world = std::string(f[0]);
    r.method = std::string(f[1]);
    if (r.world.empty() || r.method.empty()) {
      return Status::Error(ErrorCode::kParseError, "%s:%zu: empty world or method", source.c_str(),
                           line_no);
    }
    if (!ParseU64(f[2], r.seed)) {
      return Status::Error(ErrorCode::kParseError, "%s:%zu: column seed: %s is not a seed",
                           source.c_str(), line_no, Quoted(f[2]).c_str());
    }
    if (f[3] != "ok" && f[3] != "failed") {
      return Status::Error(ErrorCode::kParseError,
                           "%s:%zu: column status: %s is neither ok nor failed", source.c_str(),
                           line_no, Quoted(f[3]).c_str());
    }
    r.ok = f[3] == "ok";
    if (r.ok) {
      r.metrics.end = std::string(f[4]);
      for (std::size_t k = 0; k < kMetricCount; ++k) {
        if (!ParseDouble(std::string(f[kFixedColumns + k]), r.metrics.v[k])) {
          return Status::Error(ErrorCode::kParseError, "%s:%zu: column %s: %s is not a number",
                               source.c_str(), line_no, kInfo[k].column,
                               Quoted(f[kFixedColumns + k]).c_str());
        }
      }
    }
    if (!seen.insert({r.world, r.method, r.seed}).second) {
      return Status::Error(ErrorCode::kParseError, "%s:%zu: run %s appears twice", source.c_str(),
                           line_no, RunName(r.world, r.method, r.seed).c_str());
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string FormatTable(std::span<const RunRow> rows, std::span<const std::string> worlds,
                        std::span<const std::string> methods) {
  std::size_t ok = 0;
  for (const RunRow& r : rows) ok += r.ok ? 1 : 0;
  std::string out = "# glossy eval: Table I\n\n";
  AppendFormat(out,
               "%zu runs: %zu succeeded, %zu failed. Cells are the mean ± the sample standard "
               "deviation over the seeds whose run succeeded (n of them); a failed run enters no "
               "mean.\n",
               rows.size(), ok, rows.size() - ok);
  const bool has_ours = std::find(methods.begin(), methods.end(), "ours") != methods.end();
  for (const std::string& world : worlds) {
    AppendFormat(out, "\n## %s\n\n| method | n |", world.c_str());
    for (const MetricInfo& i : kInfo) AppendFormat(out, " %s |", i.label);
    out += "\n|---|---|";
    for (std::size_t k = 0; k < kMetricCount; ++k) out += "---|";
    out += '\n';
    std::vector<std::string> failed;
    for (const std::string& method : methods) {
      std::size_t total = 0;
      std::array<std::vector<double>, kMetricCount> values;
      for (const RunRow& r : rows) {
        if (r.world != world || r.method != method) continue;
        ++total;
        if (!r.ok) {
          failed.push_back(RunName(r.world, r.method, r.seed));
          continue;
        }
        for (std::size_t k = 0; k < kMetricCount; ++k) values[k].push_back(r.metrics.v[k]);
      }
      AppendFormat(out, "| %s | %zu/%zu |", method.c_str(), values[0].size(), total);
      for (std::size_t k = 0; k < kMetricCount; ++k) {
        out += ' ';
        out += MeanSdCell(values[k]);
        out += " |";
      }
      out += '\n';
    }
    if (!failed.empty()) {
      out += "\nFailed runs (in no mean):";
      for (const std::string& f : failed) {
        out += ' ';
        out += f;
      }
      out += '\n';
    }
    if (!has_ours || methods.size() < 2) {
      out += "\nNo paired differences: they compare `ours` with the other methods given.\n";
      continue;
    }
    out +=
        "\nPaired differences ours − method over the seeds where both runs succeeded: mean "
        "[95 % confidence interval, Student's t with n − 1 degrees of freedom].\n\n| ours − | n |";
    for (Metric m : kPaired) AppendFormat(out, " %s |", Info(m).label);
    out += "\n|---|---|";
    for (std::size_t k = 0; k < kPaired.size(); ++k) out += "---|";
    out += '\n';
    for (const std::string& method : methods) {
      if (method == "ours") continue;
      std::array<std::vector<double>, kPaired.size()> a, b;
      for (const RunRow& mine : rows) {
        if (mine.world != world || mine.method != "ours" || !mine.ok) continue;
        for (const RunRow& other : rows) {
          if (other.world != world || other.method != method || other.seed != mine.seed ||
              !other.ok)
            continue;
          for (std::size_t k = 0; k < kPaired.size(); ++k) {
            a[k].push_back(mine.metrics[kPaired[k]]);
            b[k].push_back(other.metrics[kPaired[k]]);
          }
        }
      }
      AppendFormat(out, "| %s | %zu |", method.c_str(), a[0].size());
      for (std::size_t k = 0; k < kPaired.size(); ++k) {
        out += ' ';
        out += PairedCell(PairedDifference(a[k], b[k]));
        out += " |";
      }
      out += '\n';
    }
  }
  return out;
}

Comparison Compare(std::span<const RunRow> a, std::span<const RunRow> b, const std::string& name_a,
                   const std::string& name_b) {
  // Groups (world, method) in the order they first appear in A, then in B.
  std::vector<std::pair<std::string, std::string>> groups;
  for (std::span<const RunRow> side : {a, b}) {
    for (const RunRow& r : side) {
      const std::pair<std::string, std::string> g{r.world, r.method};
      if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
    }
  }
  Comparison c;
  ojson j = ojson::object();
  j["a"] = name_a;
  j["b"] = name_b;
  ojson jgroups = ojson::array();
  AppendFormat(c.text, "A: %s\nB: %s\n", name_a.c_str(), name_b.c_str());
  for (const auto& [world, method] : groups) {
    std::array<std::vector<double>, kMetricCount> va, vb;
    std::size_t na = 0, nb = 0;
    for (const RunRow& r : a) {
      if (r.world != world || r.method != method || !r.ok) continue;
      ++na;
      for (std::size_t k = 0; k < kMetricCount; ++k) va[k].push_back(r.metrics.v[k]);
    }
    for (const RunRow& r : b) {
      if (r.world != world || r.method != method || !r.ok) continue;
      ++nb;
      for (std::size_t k = 0; k < kMetricCount; ++k) vb[k].push_back(r.metrics.v[k]);
    }
    AppendFormat(c.text, "\n%s %s: A %zu successful runs, B %zu\n  %-18s %14s %14s %14s %10s\n",
                 world.c_str(), method.c_str(), na, nb, "metric", "mean A", "mean B", "B - A",
                 "change");
    ojson g = ojson::object();
    g["world"] = world;
    g["method"] = method;
    g["runs_a"] = na;
    g["runs_b"] = nb;
    ojson metrics = ojson::object();
    for (std::size_t k = 0; k < kMetricCount; ++k) {
      const double ma = Mean(va[k]), mb = Mean(vb[k]), d = mb - ma;
      const double pct = std::isfinite(d) && ma != 0 ? 100.0 * d / std::fabs(ma) : kNaN;
      char percent[32];
      if (std::isfinite(pct)) {
        std::snprintf(percent, sizeof percent, "%+.1f %%", pct);
      } else {
        std::snprintf(percent, sizeof percent, "n/a");
      }
      AppendFormat(c.text, "  %-18s %14s %14s %14s %10s\n", kInfo[k].column,
                   Shown(ma, false).c_str(), Shown(mb, false).c_str(), Shown(d, true).c_str(),
                   percent);
      ojson m = ojson::object();
      m["a"] = ma;  // NaN (no successful run) is written as null
      m["b"] = mb;
      m["change"] = d;
      m["percent"] = pct;
      metrics[kInfo[k].column] = std::move(m);
    }
    g["metrics"] = std::move(metrics);
    jgroups.push_back(std::move(g));
  }
  j["groups"] = std::move(jgroups);
  // Runs in one evaluation only, and runs that failed in one of them.
  std::map<Key, bool> in_a, in_b;
  for (const RunRow& r : a) in_a[{r.world, r.method, r.seed}] = r.ok;
  for (const RunRow& r : b) in_b[{r.world, r.method, r.seed}] = r.ok;
  // With `other`: the runs of `from` not in `other`; without: the failed runs of `from`.
  auto list = [&](const std::map<Key, bool>& from, const std::map<Key, bool>* other,
                  const char* key, const char* title) {
    ojson names = ojson::array();
    std::string line;
    for (const auto& [k, ok] : from) {
      const bool wanted = other != nullptr ? other->count(k) == 0 : !ok;
      if (!wanted) continue;
      names.push_back(RunName(k.world, k.method, k.seed));
      line += ' ';
      line += RunName(k.world, k.method, k.seed);
    }
    AppendFormat(c.text, "\n%s:", title);
    c.text += line.empty() ? std::string(" none") : line;
    c.text += '\n';
    j[key] = std::move(names);
  };
  list(in_a, &in_b, "only_in_a", "runs only in A");
  list(in_b, &in_a, "only_in_b", "runs only in B");
  list(in_a, nullptr, "failed_in_a", "runs failed in A");
  list(in_b, nullptr, "failed_in_b", "runs failed in B");
  c.json = j.dump();
  return c;
}

}  // namespace glossy::tools::eval
