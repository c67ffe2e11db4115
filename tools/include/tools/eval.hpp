// SPDX-License-Identifier: MIT
// The pure part of `glossy eval` (docs/evaluation.md): option lists, the statistics of Table I
// (mean, sample standard deviation, Student's t, paired differences), a run's metrics.json and
// events.jsonl, results.csv and the Markdown tables. No processes, no files: unit-tested.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "alloc/status.hpp"

namespace glossy::tools::eval {

/// The methods a mission flies (policy.method), in the paper's order.
inline constexpr std::array<std::string_view, 4> kMethods = {"ours", "no_revisit", "random_revisit",
                                                             "dead_reckoning"};

/// Most seeds one evaluation takes (a typo such as 1-100000000 is refused, not started).
inline constexpr std::size_t kMaxSeeds = 10000;

/// The per-run metrics of results.csv, in column order.
enum class Metric : std::uint8_t {
  kSubmaps,
  kC2cMean,
  kC2cMedian,
  kC2cP95,
  kLoopsAccepted,
  kLoopsWrong,
  kUrFinal,
  kUrMean,
  kObservedFraction,
  kAteRmse,
  kDistance,
  kRevisits,
  kCollisions,
};
inline constexpr std::size_t kMetricCount = 13;

/// How a metric is read, written and shown.
struct MetricInfo {
  const char* column;   ///< results.csv column ("c2c_mean_m").
  const char* pointer;  ///< JSON pointer into metrics.json ("/cloud_to_cloud/mean_m").
  const char* label;    ///< Column of table.md ("C2C mean (m)").
  bool integer;         ///< Written as an integer (counts).
};

/// The description of `m`.
[[nodiscard]] const MetricInfo& Info(Metric m) noexcept;

/// What glossy eval keeps of one run's metrics.json.
struct RunMetrics {
  std::string method;                    ///< The run as metrics.json names it: policy.method,
  std::string world;                     ///< the world file's "name" (as glossyd writes it)
  std::uint64_t seed = 0;                ///< and hal.seed.
  std::string end;                       ///< Why the mission ended ("submaps", …).
  std::array<double, kMetricCount> v{};  ///< Indexed by Metric.
  std::vector<double> u_r_history;       ///< U_r after each submap's back end (Fig. 7).
  std::uint64_t map_voxels = 0;          ///< Voxels of the map volume (observed fraction's base).

  /// The value of `m`.
  [[nodiscard]] double operator[](Metric m) const noexcept {
    return v[static_cast<std::size_t>(m)];
  }
};

/// One run of an evaluation: a (world, method, seed) mission and, when it succeeded, its metrics.
struct RunRow {
  std::string world;  ///< The world file's stem ("tank").
  std::string method;
  std::uint64_t seed = 0;
  bool ok = false;  ///< Failed runs carry no metrics and enter no mean.
  RunMetrics metrics;
};

/// A submap event of events.jsonl: what Fig. 10 plots.
struct SubmapPoint {
  std::uint64_t submap = 0;         ///< 0-based index.
  std::uint64_t loop_accepted = 0;  ///< Loop closures accepted in this submap's back end.
  std::uint64_t known_voxels = 0;   ///< Map voxels known after it.
};

/// Splits a comma-separated list of `option` ("--world"); an empty list or item is an error
/// naming the option and the text.
[[nodiscard]] Result<std::vector<std::string>> SplitList(std::string_view option,
                                                         std::string_view text);

/// `--methods M[,M...]`: each one of kMethods, none twice.
[[nodiscard]] Result<std::vector<std::string>> ParseMethods(std::string_view text);

/// `--seeds A-B|A,B,C` (items may mix: "1-3,7"): non-negative integers within hal.seed's range,
/// ranges ascending, no seed twice, at most kMaxSeeds; sorted ascending.
[[nodiscard]] Result<std::vector<std::uint64_t>> ParseSeeds(std::string_view text);

/// The arithmetic mean (NaN for no values).
[[nodiscard]] double Mean(std::span<const double> x) noexcept;

/// The sample standard deviation, with n − 1 in the denominator (NaN for fewer than 2 values).
[[nodiscard]] double SampleSd(std::span<const double> x) noexcept;

/// The p-quantile of Student's t distribution with `dof` > 0 degrees of freedom, 0 < p < 1:
/// exact for 1 and 2 degrees of freedom, otherwise the root of the CDF (regularised incomplete
/// beta function) to about 1e-12 relative.
[[nodiscard]] double StudentTQuantile(double p, double dof) noexcept;

/// A paired difference a_i − b_i over n pairs with its two-sided 95 % confidence interval
/// mean ± t(0.975, n − 1) · sd / √n; lo and hi are NaN for n < 2.
struct PairedCi {
  std::size_t n = 0;
  double mean = 0, sd = 0, lo = 0, hi = 0;
};

/// The paired difference of `a` and `b` (same length: pair i is a[i], b[i]).
[[nodiscard]] PairedCi PairedDifference(std::span<const double> a, std::span<const double> b);

/// Reads the metrics of a run from its metrics.json text (with the method, world and seed it
/// names); `source` (the file) starts every error, which names the JSON pointer that is missing,
/// null or of the wrong type.
[[nodiscard]] Result<RunMetrics> ParseMetrics(std::string_view text, const std::string& source);

/// Checks that `m`, read from `source`, is the run's: its method, world (the world file's "name",
/// which glossyd writes) and seed. The error names the file, the field, its value and the run's.
[[nodiscard]] Status CheckRunIdentity(const RunMetrics& m, const std::string& source,
                                      std::string_view world, std::string_view method,
                                      std::uint64_t seed);

/// The submap events of an events.jsonl text, in file order; errors name source:line.
[[nodiscard]] Result<std::vector<SubmapPoint>> ParseSubmapEvents(std::string_view text,
                                                                 const std::string& source);

/// The header line of results.csv (with its newline).
[[nodiscard]] std::string ResultsCsvHeader();

/// results.csv: the header and one row per run in the order given; numbers %.9g (integers as
/// integers), a failed run's metrics empty. Nothing that differs between two evaluations of the
/// same configuration (no time, no path).
[[nodiscard]] std::string FormatResultsCsv(std::span<const RunRow> rows);

/// Parses a results.csv text (as FormatResultsCsv writes it); errors name source:line and the
/// column.
[[nodiscard]] Result<std::vector<RunRow>> ParseResultsCsv(std::string_view text,
                                                          const std::string& source);

/// table.md: per world, Table I (rows: `methods` in order; cells mean ± sd over the successful
/// seeds) and the paired differences of `ours` against every other method for C2C mean, loop
/// closures and observed fraction (mean and 95 % interval over the seeds where both succeeded).
[[nodiscard]] std::string FormatTable(std::span<const RunRow> rows,
                                      std::span<const std::string> worlds,
                                      std::span<const std::string> methods);

/// The comparison of two evaluations (A, B): per world and method the mean of every metric in
/// A and B over their successful runs, B − A and its percentage of |A|, then the runs present in
/// only one of them. As text (for stderr) and as one JSON line (for stdout, no newline).
struct Comparison {
  std::string text;
  std::string json;
};
[[nodiscard]] Comparison Compare(std::span<const RunRow> a, std::span<const RunRow> b,
                                 const std::string& name_a, const std::string& name_b);

/// The name of a run: "<world>-<method>-<seed>" (its directory under DIR/runs).
[[nodiscard]] std::string RunName(std::string_view world, std::string_view method,
                                  std::uint64_t seed);

}  // namespace glossy::tools::eval
