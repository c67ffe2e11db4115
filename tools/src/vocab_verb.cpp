// SPDX-License-Identifier: MIT
// glossy vocab build|info: the bag of 3D words (k-means++ over SHOT descriptors).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "features/harris.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"
#include "hal/from_config.hpp"
#include "hal/replay/log_format.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sonar_geometry.hpp"
#include "io/file.hpp"
#include "nav/dead_reckoning.hpp"
#include "saliency/vocabulary.hpp"
#include "submap/submap_builder.hpp"
#include "tools/cloud_features.hpp"
#include "tools/number_option.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy vocab build (LOG|CLOUD.pcd|CLOUD.ply)... --words K -o FILE [--seed N]\n"
    "                          [--normal-radius R] [--shot-radius R] [--harris-radius R]\n"
    "                          [--harris-threshold T]\n"
    "                          [--config FILE] [--set path=value]...\n"
    "       glossy vocab info FILE\n"
    "build: SHOT352 at the Harris3D keypoints of every submap, clustered by k-means++ into K\n"
    "words (docs/vocabulary-format.md). A recorded log (glossy sim --record, or a vehicle log)\n"
    "is replayed through dead reckoning and cut into submaps of capacities.scans_per_submap\n"
    "scans; a point cloud file is one submap. Defaults: seed 1, radii 0.15/0.3/0.3 m (each in\n"
    "(0, 1e4]), threshold 1e-4; K in [2, 100000].\n";

int Usage(const std::string& message) { return UsageError("vocab", message, kUsage); }

// Appends the SHOT descriptors at the keypoints of `cloud` to `out`; returns how many.
Result<std::size_t> Describe(features::PointCloud cloud, float normal_r, float shot_r,
                             const features::HarrisOptions& harris, std::vector<float>& out) {
  CloudFeatures f(std::move(cloud));
  GLOSSY_RETURN_IF_ERROR(f.Compute(normal_r, harris));
  std::size_t added = 0;
  for (const features::Keypoint& k : f.keypoints()) {
    features::ShotDescriptor d;
    if (!f.Shot(k.position, shot_r, d)) continue;
    out.insert(out.end(), d.begin(), d.end());
    ++added;
  }
  return added;
}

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

struct LogCount {
  std::size_t submaps = 0, descriptors = 0;
};

// Replays a log through dead reckoning into submaps and describes each one.
Result<LogCount> DescribeLog(const std::string& path, const config::Config& c, float normal_r,
                             float shot_r, const features::HarrisOptions& harris,
                             std::vector<float>& out) {
  hal::replay::ReplayOptions ro;
  ro.validation = hal::ValidationFromConfig(c);
  hal::replay::ReplayHal replay(ro);
  GLOSSY_RETURN_IF_ERROR(replay.Open(path));
  const std::size_t scans = static_cast<std::size_t>(c.capacities.scans_per_submap);
  std::vector<std::byte> memory(submap::SubmapBuilder::RequiredBytes(scans, hal::kMaxBeams));
  alloc::Arena arena(memory);
  submap::SubmapBuilder builder;
  GLOSSY_RETURN_IF_ERROR(builder.Init(arena, scans, hal::kMaxBeams));
  nav::DeadReckoning dr;
  LogCount count;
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
    features::PointCloud cloud;
    cloud.points.assign(m.points.begin(), m.points.end());
    cloud.viewpoint = m.mean_origin;
    if (cloud.points.size() < 10) continue;
    const Result<std::size_t> added = Describe(std::move(cloud), normal_r, shot_r, harris, out);
    if (!added.ok()) return added.status();
    ++count.submaps;
    count.descriptors += *added;
  }
  return count;
}

}  // namespace

int RunVocab(int argc, char** argv) {
  if (argc < 2) return Usage("expected build or info");
  const std::string action = argv[1];
  if (action == "--help" || action == "-h") {
    std::fputs(kUsage, stdout);
    return firmware_app::kExitOk;
  }
  if (action == "info") {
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
  if (action != "build") return Usage("unknown action '" + action + "'");
  std::vector<std::string> inputs;
  std::string output;
  firmware_app::ConfigArgs cargs;
  std::uint64_t words = 0, seed = 1;
  float normal_r = 0.15f, shot_r = 0.3f;
  features::HarrisOptions harris;
  harris.radius = 0.3f;
  harris.threshold = 1e-4f;
  const OptionRange<float> radius{0, features::kMaxRadius_m, true};
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    Status parsed;
    // Stores the parsed value of the option in the type the computation uses.
    auto take = [&](auto* out, auto range) {
      const auto v = ParseOption(a, i + 1 < argc ? argv[i + 1] : nullptr, range);
      ++i;
      if (v.ok()) *out = *v;
      parsed = v.status();
    };
    std::string cerr;
    if (cargs.Consume(argc, argv, i, cerr)) continue;
    if (!cerr.empty()) return Usage(cerr);
    if (a == "--words") {
      take(&words, OptionRange<std::uint64_t>{2, 100000});
    } else if (a == "--seed") {
      take(&seed, OptionRange<std::uint64_t>{});
    } else if (a == "--normal-radius") {
      take(&normal_r, radius);
    } else if (a == "--shot-radius") {
      take(&shot_r, radius);
    } else if (a == "--harris-radius") {
      take(&harris.radius, radius);
    } else if (a == "--harris-threshold") {
      take(&harris.threshold, OptionRange<float>{-INFINITY, INFINITY});
    } else if (a == "-o") {
      if (i + 1 >= argc) return Usage("-o needs a file");
      output = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else {
      inputs.push_back(a);
    }
    if (!parsed.ok()) return Usage(parsed.c_str());
  }
  if (inputs.empty() || output.empty() || words == 0)
    return Usage("build needs clouds, --words and -o");
  config::Config config;
  if (!firmware_app::LoadOrReport("glossy vocab", cargs, config)) return firmware_app::kExitFailure;
  std::vector<float> descriptors;
  std::size_t submaps = 0;
  for (const std::string& path : inputs) {
    const Result<bool> is_log = IsLog(path);
    if (!is_log.ok()) {
      std::fprintf(stderr, "glossy vocab: %s\n", is_log.status().c_str());
      return firmware_app::kExitFailure;
    }
    if (*is_log) {
      const Result<LogCount> n = DescribeLog(path, config, normal_r, shot_r, harris, descriptors);
      if (!n.ok()) {
        std::fprintf(stderr, "glossy vocab: %s\n", n.status().c_str());
        return firmware_app::kExitFailure;
      }
      submaps += n->submaps;
      std::fprintf(stderr, "glossy vocab: %s: %zu submaps, %zu descriptors\n", path.c_str(),
                   n->submaps, n->descriptors);
      continue;
    }
    ++submaps;
    Result<features::PointCloud> cloud = features::ReadPointCloud(path);
    if (!cloud.ok()) {
      std::fprintf(stderr, "glossy vocab: %s\n", cloud.status().c_str());
      return firmware_app::kExitFailure;
    }
    const Result<std::size_t> added =
        Describe(std::move(cloud).value(), normal_r, shot_r, harris, descriptors);
    if (!added.ok()) {
      std::fprintf(stderr, "glossy vocab: %s: %s\n", path.c_str(), added.status().c_str());
      return firmware_app::kExitFailure;
    }
    std::fprintf(stderr, "glossy vocab: %s: %zu descriptors\n", path.c_str(), *added);
  }
  const Result<saliency::Vocabulary> v = saliency::Vocabulary::Build(
      descriptors, features::kShotSize, static_cast<std::size_t>(words), seed);
  if (!v.ok()) {
    std::fprintf(stderr, "glossy vocab: %s\n", v.status().c_str());
    return firmware_app::kExitFailure;
  }
  const Status s = v->Save(output);
  if (!s.ok()) {
    std::fprintf(stderr, "glossy vocab: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  std::printf(
      "{\"output\":\"%s\",\"inputs\":%zu,\"submaps\":%zu,\"descriptors\":%zu,\"words\":%zu,"
      "\"seed\":%llu}\n",
      output.c_str(), inputs.size(), submaps, descriptors.size() / features::kShotSize, v->size(),
      static_cast<unsigned long long>(v->seed()));
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
