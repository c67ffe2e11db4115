// SPDX-License-Identifier: MIT
// glossy vocab build|info: the bag of 3D words (k-means++ over SHOT descriptors).
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <fstream>

#include "config/config.hpp"
#include "features/harris.hpp"
#include "nav/dead_reckoning.hpp"
#include "replay/log_format.hpp"
#include "replay/replay_hal.hpp"
#include "sim/sim_hal.hpp"
#include "submap/submap_builder.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"
#include "saliency/vocabulary.hpp"
#include "tools/cloud_features.hpp"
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
    "scans; a point cloud file is one submap. Defaults: seed 1, radii 0.15/0.3/0.3 m,\n"
    "threshold 1e-4.\n";

int Usage(const std::string& message) { return UsageError("vocab", message, kUsage); }

// Appends the SHOT descriptors at the keypoints of `cloud` to `out`; returns how many.
Result<std::size_t> Describe(features::PointCloud cloud, double normal_r, double shot_r,
                             const features::HarrisOptions& harris, std::vector<float>& out) {
  CloudFeatures f(std::move(cloud));
  GLOSSY_RETURN_IF_ERROR(f.Compute(static_cast<float>(normal_r), harris));
  std::size_t added = 0;
  for (const features::Keypoint& k : f.keypoints()) {
    features::ShotDescriptor d;
    if (!f.Shot(k.position, static_cast<float>(shot_r), d)) continue;
    out.insert(out.end(), d.begin(), d.end());
    ++added;
  }
  return added;
}

bool IsLog(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[sizeof(replay::kMagic)] = {};
  return in.read(magic, sizeof(magic)) && std::memcmp(magic, replay::kMagic, sizeof(magic)) == 0;
}

struct LogCount {
  std::size_t submaps = 0, descriptors = 0;
};

// Replays a log through dead reckoning into submaps and describes each one.
Result<LogCount> DescribeLog(const std::string& path, const config::Config& c, double normal_r,
                             double shot_r, const features::HarrisOptions& harris,
                             std::vector<float>& out) {
  replay::ReplayOptions ro;
  ro.validation = sim::ValidationFromConfig(c);
  replay::ReplayHal replay(ro);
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
    return app::kExitOk;
  }
  if (action == "info") {
    if (argc != 3) return Usage("info takes one FILE");
    const Result<saliency::Vocabulary> v = saliency::Vocabulary::Load(argv[2]);
    if (!v.ok()) {
      std::fprintf(stderr, "glossy vocab: %s\n", v.status().c_str());
      std::printf("{\"file\":\"%s\",\"ok\":false}\n", argv[2]);
      return app::kExitFailure;
    }
    std::printf("{\"file\":\"%s\",\"ok\":true,\"words\":%zu,\"dimension\":%zu,\"seed\":%llu,"
                "\"training_descriptors\":%llu}\n",
                argv[2], v->size(), v->dimension(), static_cast<unsigned long long>(v->seed()),
                static_cast<unsigned long long>(v->training_count()));
    return app::kExitOk;
  }
  if (action != "build") return Usage("unknown action '" + action + "'");
  std::vector<std::string> inputs;
  std::string output;
  app::ConfigArgs cargs;
  double words = 0, seed = 1, normal_r = 0.15, shot_r = 0.3;
  features::HarrisOptions harris;
  harris.radius = 0.3f;
  harris.threshold = 1e-4f;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto number = [&](double* out) {
      if (i + 1 >= argc) return false;
      char* end = nullptr;
      *out = std::strtod(argv[++i], &end);
      return *end == '\0' && *out >= 0 && *out < 1e12;
    };
    double v = 0;
    std::string cerr;
    if (cargs.Consume(argc, argv, i, cerr)) continue;
    if (!cerr.empty()) return Usage(cerr);
    if (a == "--words") {
      if (!number(&words) || words < 2) return Usage("--words needs a count of at least 2");
    } else if (a == "--seed") {
      if (!number(&seed)) return Usage("--seed needs a non-negative integer");
    } else if (a == "--normal-radius") {
      if (!number(&normal_r) || normal_r <= 0) return Usage("--normal-radius needs a positive number");
    } else if (a == "--shot-radius") {
      if (!number(&shot_r) || shot_r <= 0) return Usage("--shot-radius needs a positive number");
    } else if (a == "--harris-radius") {
      if (!number(&v) || v <= 0) return Usage("--harris-radius needs a positive number");
      harris.radius = static_cast<float>(v);
    } else if (a == "--harris-threshold") {
      if (!number(&v)) return Usage("--harris-threshold needs a number");
      harris.threshold = static_cast<float>(v);
    } else if (a == "-o") {
      if (i + 1 >= argc) return Usage("-o needs a file");
      output = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else {
      inputs.push_back(a);
    }
  }
  if (inputs.empty() || output.empty() || words == 0) return Usage("build needs clouds, --words and -o");
  config::Config config;
  if (!app::LoadOrReport("glossy vocab", cargs, config)) return app::kExitFailure;
  std::vector<float> descriptors;
  std::size_t submaps = 0;
  for (const std::string& path : inputs) {
    if (IsLog(path)) {
      const Result<LogCount> n = DescribeLog(path, config, normal_r, shot_r, harris, descriptors);
      if (!n.ok()) {
        std::fprintf(stderr, "glossy vocab: %s\n", n.status().c_str());
        return app::kExitFailure;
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
      return app::kExitFailure;
    }
    const Result<std::size_t> added = Describe(std::move(cloud).value(), normal_r, shot_r, harris, descriptors);
    if (!added.ok()) {
      std::fprintf(stderr, "glossy vocab: %s: %s\n", path.c_str(), added.status().c_str());
      return app::kExitFailure;
    }
    std::fprintf(stderr, "glossy vocab: %s: %zu descriptors\n", path.c_str(), *added);
  }
  const Result<saliency::Vocabulary> v = saliency::Vocabulary::Build(
      descriptors, features::kShotSize, static_cast<std::size_t>(words), static_cast<std::uint64_t>(seed));
  if (!v.ok()) {
    std::fprintf(stderr, "glossy vocab: %s\n", v.status().c_str());
    return app::kExitFailure;
  }
  const Status s = v->Save(output);
  if (!s.ok()) {
    std::fprintf(stderr, "glossy vocab: %s\n", s.c_str());
    return app::kExitFailure;
  }
  std::printf("{\"output\":\"%s\",\"inputs\":%zu,\"submaps\":%zu,\"descriptors\":%zu,\"words\":%zu,"
              "\"seed\":%llu}\n",
              output.c_str(), inputs.size(), submaps, descriptors.size() / features::kShotSize, v->size(),
              static_cast<unsigned long long>(v->seed()));
  return app::kExitOk;
}

}  // namespace glossy::tools
