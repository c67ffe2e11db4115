// SPDX-License-Identifier: MIT
// glossy vocab build|words|info: the bag of 3D words (k-means++ over SHOT descriptors), and the
// words and GloSSy scores it gives the submaps of recorded logs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "features/cloud_bundle.hpp"
#include "features/describe.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"
#include "firmware_app/number_option.hpp"
#include "hal/from_config.hpp"
#include "hal/replay/log_format.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sonar_geometry.hpp"
#include "io/file.hpp"
#include "mission/from_config.hpp"
#include "nav/dead_reckoning.hpp"
#include "saliency/glossy.hpp"
#include "saliency/vocabulary.hpp"
#include "submap/submap_builder.hpp"
#include "tools/cloud_features.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy vocab build (LOG|CLOUD.pcd|CLOUD.ply)... --words K -o FILE [--seed N]\n"
    "                          [DESCRIBE OPTIONS] [--config FILE] [--set path=value]...\n"
    "       glossy vocab words VOCAB LOG... [DESCRIBE OPTIONS] [--config FILE]\n"
    "                          [--set path=value]...\n"
    "       glossy vocab info FILE\n"
    "DESCRIBE OPTIONS: [--normal-radius R] [--shot-radius R] [--harris-radius R]\n"
    "                  [--harris-threshold T]; defaults features.normal_radius_m,\n"
    "                  features.shot_radius_m, features.harris_radius_m and\n"
    "                  features.harris_threshold of the configuration (each radius in (0, 1e4]).\n"
    "A recorded log (glossy sim --record, or a vehicle log) is replayed through dead reckoning\n"
    "and cut into submaps of capacities.scans_per_submap scans, each described as the mission\n"
    "does (features::Describe: normals, Harris3D keypoints, at most\n"
    "capacities.max_keypoints_per_submap, SHOT352 at each).\n"
    "build: clusters the descriptors of every submap by k-means++ into K words\n"
    "(docs/vocabulary-format.md); a point cloud file is one submap. Seed 1 by default; K in\n"
    "[2, 100000].\n"
    "words: assigns each descriptor its word in VOCAB and reports per submap (stderr) the points,\n"
    "keypoints, descriptors, distinct words and the GloSSy score S_G (Eq. 2) over all the\n"
    "submaps, and (stdout, JSON) min/median/max of each over the submaps.\n"
    "info: the vocabulary file's words, dimension, seed and training size.\n";

int Usage(const std::string& message) { return UsageError("vocab", message, kUsage); }

// True when `path` is a regular file that starts with the log magic; an error when it is no
// regular file (a directory, a device, a FIFO: never read or blocked on).
Result<bool> IsLog(const std::string& path) {
  Result<std::FILE*> f = io::OpenRegularFile(path, io::kUnbounded, "log or point-cloud");
  if (!f.ok()) return f.status();
  char magic[sizeof(hal::replay::kMagic)] = {};
  const bool is_log = std::fread(magic, 1, sizeof(magic), *f) == sizeof(magic) &&
                      std::memcmp(magic, hal::replay::kMagic, sizeof(magic)) == 0;
  std::fclose(*f);
  return is_log;
}

// What describing one submap gave.
struct SubmapCount {
  std::size_t points = 0, keypoints = 0, dropped_keypoints = 0, descriptors = 0;
  double describe_ms = 0;
};

// One bundle sized as the mission's (the submap builder's points, the configured keypoints),
// reused for every submap of every log.
class SubmapDescriber {
 public:
  SubmapDescriber(const config::Config& c, const features::DescribeOptions& o)
      : scans_(static_cast<std::size_t>(c.capacities.scans_per_submap)),
        options_(o),
        bundle_(scans_ * hal::kMaxBeams,
                static_cast<std::size_t>(c.capacities.max_keypoints_per_submap)) {}

  // Describes `m` (its points facing its mean sonar origin), calling on_descriptor for each.
  Result<SubmapCount> Describe(
      const submap::Submap& m,
      const std::function<void(const features::ShotDescriptor&)>& on_descriptor) {
    GLOSSY_RETURN_IF_ERROR(bundle_.status());
    SubmapCount n;
    n.points = m.points.size();
    const std::uint64_t overflows = bundle_->keypoints().Stats().overflows;
    const auto t0 = std::chrono::steady_clock::now();
    const Result<std::size_t> d =
        features::Describe(*bundle_, m.points.span(), m.mean_origin, options_, on_descriptor);
    const auto t1 = std::chrono::steady_clock::now();
    if (!d.ok()) return d.status();
    n.descriptors = *d;
    n.keypoints = bundle_->keypoints().size();
    n.dropped_keypoints =
        static_cast<std::size_t>(bundle_->keypoints().Stats().overflows - overflows);
    n.describe_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    return n;
  }

  [[nodiscard]] std::size_t scans_per_submap() const { return scans_; }

 private:
  std::size_t scans_;
  features::DescribeOptions options_;
  features::OwnedCloudBundle bundle_;
};

// Replays a log through dead reckoning into submaps and calls on_submap for each closed one
// with at least 10 points (returning its status); returns how many it was called for.
Result<std::size_t> ForEachSubmap(const std::string& path, const config::Config& c,
                                  std::size_t scans,
                                  const std::function<Status(const submap::Submap&)>& on_submap) {
  hal::replay::ReplayOptions ro;
  ro.validation = hal::ValidationFromConfig(c);
  hal::replay::ReplayHal replay(ro);
  GLOSSY_RETURN_IF_ERROR(replay.Open(path));
  std::vector<std::byte> memory(submap::SubmapBuilder::RequiredBytes(scans, hal::kMaxBeams));
  alloc::Arena arena(memory);
  submap::SubmapBuilder builder;
  GLOSSY_RETURN_IF_ERROR(
      builder.Init(arena, scans, hal::kMaxBeams, mission::SubmapAnchorFromConfig(c)));
  nav::DeadReckoning dr;
  dr.Configure(mission::DeadReckoningFaultsFromConfig(c));  // as the mission's
  std::size_t submaps = 0;
  hal::SensorSample s;
  for (;;) {
    const hal::NextResult r = replay.Next(s, 0);
    if (r.outcome == hal::NextOutcome::kError) return r.status;
    if (r.outcome != hal::NextOutcome::kSample) break;
    dr.OnSample(s);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr || !dr.Ready()) continue;
    if (!builder.AddScan(*scan, dr.Pose3At(scan->stamp_us))) continue;
    const submap::Submap& m = builder.Current();
    if (m.points.size() < 10) continue;
    GLOSSY_RETURN_IF_ERROR(on_submap(m));
    ++submaps;
  }
  return submaps;
}

// The command line of build and words (the action decides which parts it takes).
struct Args {
  std::vector<std::string> inputs;
  std::string output;
  firmware_app::ConfigArgs cargs;
  std::uint64_t words = 0, seed = 1;
  bool have_words = false, have_seed = false;
  std::optional<float> normal_r, shot_r, harris_r, harris_threshold;
};

// Parses argv[2…]; returns an empty string or the usage error.
std::string Parse(int argc, char** argv, Args& out) {
  const firmware_app::OptionRange<float> radius{0, features::kMaxRadius_m, true};
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    Status parsed;
    // Stores the parsed value of the option in the type the computation uses.
    auto take = [&](auto* dst, auto range) {
      const auto v = firmware_app::ParseOption(a, i + 1 < argc ? argv[i + 1] : nullptr, range);
      ++i;
      if (v.ok()) *dst = *v;
      parsed = v.status();
    };
    auto take_float = [&](std::optional<float>* dst, firmware_app::OptionRange<float> range) {
      float v = 0;
      take(&v, range);
      if (parsed.ok()) *dst = v;
    };
    std::string cerr;
    if (out.cargs.Consume(argc, argv, i, cerr)) continue;
    if (!cerr.empty()) return cerr;
    if (a == "--words") {
      take(&out.words, firmware_app::OptionRange<std::uint64_t>{2, 100000});
      out.have_words = true;
    } else if (a == "--seed") {
      take(&out.seed, firmware_app::OptionRange<std::uint64_t>{});
      out.have_seed = true;
    } else if (a == "--normal-radius") {
      take_float(&out.normal_r, radius);
    } else if (a == "--shot-radius") {
      take_float(&out.shot_r, radius);
    } else if (a == "--harris-radius") {
      take_float(&out.harris_r, radius);
    } else if (a == "--harris-threshold") {
      take_float(&out.harris_threshold, firmware_app::OptionRange<float>{-INFINITY, INFINITY});
    } else if (a == "-o") {
      if (i + 1 >= argc) return "-o needs a file";
      out.output = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return "unknown option '" + a + "'";
    } else {
      out.inputs.push_back(a);
    }
    if (!parsed.ok()) return parsed.c_str();
  }
  return {};
}

// The configuration's describe settings with the command line's overrides.
features::DescribeOptions Options(const config::Config& c, const Args& a) {
  features::DescribeOptions o = mission::DescribeOptionsFromConfig(c);
  if (a.normal_r) o.normal_radius_m = *a.normal_r;
  if (a.shot_r) o.shot_radius_m = *a.shot_r;
  if (a.harris_r) o.harris.radius = *a.harris_r;
  if (a.harris_threshold) o.harris.threshold = *a.harris_threshold;
  return o;
}

int Fail(const Status& s) {
  std::fprintf(stderr, "glossy vocab: %s\n", s.c_str());
  return firmware_app::kExitFailure;
}

int RunInfo(int argc, char** argv) {
  if (argc != 3) return Usage("info takes one FILE");
  const Result<saliency::Vocabulary> v = saliency::Vocabulary::Load(argv[2]);
  if (!v.ok()) {
    std::fprintf(stderr, "glossy vocab: %s\n", v.status().c_str());
    std::printf("{\"file\":\"%s\",\"ok\":false}\n", argv[2]);
    return firmware_app::kExitFailure;
  }
  std::printf(
      "{\"file\":\"%s\",\"ok\":true,\"words\":%zu,\"dimension\":%zu,\"seed\":%llu,"
      "\"training_descriptors\":%llu}\n",
      argv[2], v->size(), v->dimension(), static_cast<unsigned long long>(v->seed()),
      static_cast<unsigned long long>(v->training_count()));
  return firmware_app::kExitOk;
}

int RunBuild(const Args& args) {
  if (args.inputs.empty() || args.output.empty() || !args.have_words)
    return Usage("build needs clouds, --words and -o");
  config::Config config;
  if (!firmware_app::LoadOrReport("glossy vocab", args.cargs, config))
    return firmware_app::kExitFailure;
  const features::DescribeOptions o = Options(config, args);
  if (Status s = features::Validate(o); !s.ok()) return Fail(s);
  std::fprintf(stderr,
               "glossy vocab: normal radius %g m, harris radius %g m, threshold %g, shot radius "
               "%g m\n",
               static_cast<double>(o.normal_radius_m), static_cast<double>(o.harris.radius),
               static_cast<double>(o.harris.threshold), static_cast<double>(o.shot_radius_m));
  std::vector<float> descriptors;
  const auto append = [&](const features::ShotDescriptor& d) {
    descriptors.insert(descriptors.end(), d.begin(), d.end());
  };
  SubmapDescriber describer(config, o);
  std::size_t submaps = 0, dropped = 0;
  double describe_ms = 0, describe_max_ms = 0;
  for (const std::string& path : args.inputs) {
    const Result<bool> is_log = IsLog(path);
    if (!is_log.ok()) return Fail(is_log.status());
    if (*is_log) {
      std::size_t added = 0;
      const Result<std::size_t> n = ForEachSubmap(
          path, config, describer.scans_per_submap(), [&](const submap::Submap& m) -> Status {
            const Result<SubmapCount> c = describer.Describe(m, append);
            if (!c.ok()) return c.status();
            added += c->descriptors;
            dropped += c->dropped_keypoints;
            describe_ms += c->describe_ms;
            describe_max_ms = std::max(describe_max_ms, c->describe_ms);
            return Status::Ok();
          });
      if (!n.ok()) return Fail(n.status());
      submaps += *n;
      std::fprintf(stderr, "glossy vocab: %s: %zu submaps, %zu descriptors\n", path.c_str(), *n,
                   added);
      continue;
    }
    ++submaps;
    Result<features::PointCloud> cloud = features::ReadPointCloud(path);
    if (!cloud.ok()) return Fail(cloud.status());
    CloudFeatures f(std::move(cloud).value());
    const Result<std::size_t> added = f.Describe(o, append);
    if (!added.ok()) {
      std::fprintf(stderr, "glossy vocab: %s: %s\n", path.c_str(), added.status().c_str());
      return firmware_app::kExitFailure;
    }
    std::fprintf(stderr, "glossy vocab: %s: %zu descriptors\n", path.c_str(), *added);
  }
  const Result<saliency::Vocabulary> v = saliency::Vocabulary::Build(
      descriptors, features::kShotSize, static_cast<std::size_t>(args.words), args.seed);
  if (!v.ok()) return Fail(v.status());
  if (Status s = v->Save(args.output); !s.ok()) return Fail(s);
  std::printf(
      "{\"output\":\"%s\",\"inputs\":%zu,\"submaps\":%zu,\"descriptors\":%zu,\"words\":%zu,"
      "\"seed\":%llu,\"dropped_keypoints\":%zu,\"describe_ms_mean\":%.1f,\"describe_ms_max\":"
      "%.1f}\n",
      args.output.c_str(), args.inputs.size(), submaps, descriptors.size() / features::kShotSize,
      v->size(), static_cast<unsigned long long>(v->seed()), dropped,
      submaps > 0 ? describe_ms / static_cast<double>(submaps) : 0.0, describe_max_ms);
  return firmware_app::kExitOk;
}

// The median of `v` (the mean of the two middle values for an even count; 0 when empty).
double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// "name":{"min":…,"median":…,"max":…} of `v`.
void PrintSpread(const char* name, const std::vector<double>& v) {
  const double lo = v.empty() ? 0 : *std::min_element(v.begin(), v.end());
  const double hi = v.empty() ? 0 : *std::max_element(v.begin(), v.end());
  std::printf("\"%s\":{\"min\":%.4g,\"median\":%.4g,\"max\":%.4g}", name, lo, Median(v), hi);
}

int RunWords(const Args& args) {
  if (args.inputs.size() < 2) return Usage("words needs VOCAB and at least one LOG");
  if (!args.output.empty() || args.have_words || args.have_seed)
    return Usage("words takes no -o, --words or --seed");
  config::Config config;
  if (!firmware_app::LoadOrReport("glossy vocab", args.cargs, config))
    return firmware_app::kExitFailure;
  const features::DescribeOptions o = Options(config, args);
  if (Status s = features::Validate(o); !s.ok()) return Fail(s);
  const std::string& vocab_path = args.inputs.front();
  const Result<saliency::Vocabulary> vocab = saliency::Vocabulary::Load(vocab_path);
  if (!vocab.ok()) return Fail(vocab.status());
  if (vocab->dimension() != features::kShotSize) {
    return Fail(Status::Error(ErrorCode::kInvalidArgument,
                              "%s: words of dimension %zu, SHOT352 needs %zu", vocab_path.c_str(),
                              vocab->dimension(), features::kShotSize));
  }
  struct Row {
    std::size_t log = 0, submap = 0;
    SubmapCount count;
    std::vector<std::uint32_t> words;
  };
  std::vector<Row> rows;
  std::vector<char> seen(vocab->size());
  SubmapDescriber describer(config, o);
  for (std::size_t l = 1; l < args.inputs.size(); ++l) {
    const std::string& path = args.inputs[l];
    std::size_t index = 0;
    const Result<std::size_t> n = ForEachSubmap(
        path, config, describer.scans_per_submap(), [&](const submap::Submap& m) -> Status {
          std::fill(seen.begin(), seen.end(), 0);
          const Result<SubmapCount> c = describer.Describe(
              m, [&](const features::ShotDescriptor& d) { seen[vocab->Assign(d)] = 1; });
          if (!c.ok()) return c.status();
          Row r{l, index++, *c, {}};
          for (std::uint32_t w = 0; w < seen.size(); ++w) {
            if (seen[w] != 0) r.words.push_back(w);
          }
          rows.push_back(std::move(r));
          return Status::Ok();
        });
    if (!n.ok()) return Fail(n.status());
    if (*n == 0) {
      return Fail(Status::Error(ErrorCode::kInvalidArgument, "%s: no submap of %zu scans",
                                path.c_str(), describer.scans_per_submap()));
    }
  }
  saliency::GlossyIndex index;
  std::vector<std::byte> memory(saliency::GlossyIndex::RequiredBytes(rows.size(), vocab->size()));
  alloc::Arena arena(memory);
  if (Status s = index.Init(arena, rows.size(), vocab->size()); !s.ok()) return Fail(s);
  for (const Row& r : rows) {
    const Result<std::uint32_t> added = index.AddSubmap(r.words);
    if (!added.ok()) return Fail(added.status());
  }
  std::vector<double> points, keypoints, descriptors, words, scores;
  std::size_t dropped = 0;
  double total_ms = 0, max_ms = 0;
  std::fprintf(stderr, "%-4s %-6s %7s %9s %11s %5s %6s %8s\n", "log", "submap", "points",
               "keypoints", "descriptors", "words", "S_G", "ms");
  for (std::size_t s = 0; s < rows.size(); ++s) {
    const Row& r = rows[s];
    const double score = index.Score(static_cast<std::uint32_t>(s));
    std::fprintf(stderr, "%-4zu %-6zu %7zu %9zu %11zu %5zu %6.3f %8.1f\n", r.log, r.submap,
                 r.count.points, r.count.keypoints, r.count.descriptors, r.words.size(), score,
                 r.count.describe_ms);
    points.push_back(static_cast<double>(r.count.points));
    keypoints.push_back(static_cast<double>(r.count.keypoints));
    descriptors.push_back(static_cast<double>(r.count.descriptors));
    words.push_back(static_cast<double>(r.words.size()));
    scores.push_back(score);
    dropped += r.count.dropped_keypoints;
    total_ms += r.count.describe_ms;
    max_ms = std::max(max_ms, r.count.describe_ms);
  }
  std::printf("{\"vocabulary\":\"%s\",\"logs\":%zu,\"submaps\":%zu,", vocab_path.c_str(),
              args.inputs.size() - 1, rows.size());
  PrintSpread("points", points);
  std::putchar(',');
  PrintSpread("keypoints", keypoints);
  std::putchar(',');
  PrintSpread("descriptors", descriptors);
  std::putchar(',');
  PrintSpread("words_per_submap", words);
  std::putchar(',');
  PrintSpread("glossy_score", scores);
  std::printf(",\"dropped_keypoints\":%zu,\"describe_ms_mean\":%.1f,\"describe_ms_max\":%.1f}\n",
              dropped, total_ms / static_cast<double>(rows.size()), max_ms);
  return firmware_app::kExitOk;
}

}  // namespace

int RunVocab(int argc, char** argv) {
  if (argc < 2) return Usage("expected build, words or info");
  const std::string action = argv[1];
  if (action == "--help" || action == "-h") {
    std::fputs(kUsage, stdout);
    return firmware_app::kExitOk;
  }
  if (action == "info") return RunInfo(argc, argv);
  if (action != "build" && action != "words") return Usage("unknown action '" + action + "'");
  Args args;
  if (const std::string e = Parse(argc, argv, args); !e.empty()) return Usage(e);
  return action == "build" ? RunBuild(args) : RunWords(args);
}

}  // namespace glossy::tools
