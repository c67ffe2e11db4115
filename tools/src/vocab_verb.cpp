// SPDX-License-Identifier: MIT
// glossy vocab build|info: the bag of 3D words (k-means++ over SHOT descriptors).
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "features/harris.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"
#include "saliency/vocabulary.hpp"
#include "tools/cloud_features.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy vocab build CLOUD.(pcd|ply)... --words K -o FILE [--seed N]\n"
    "                          [--normal-radius R] [--shot-radius R] [--harris-radius R]\n"
    "                          [--harris-threshold T]\n"
    "       glossy vocab info FILE\n"
    "build: SHOT352 at the Harris3D keypoints of every cloud (each a submap), clustered by\n"
    "k-means++ into K words (docs/vocabulary-format.md). Defaults: seed 1, radii 0.15/0.3/0.3 m,\n"
    "threshold 1e-4. (Training from recorded logs comes with the log format of the HAL issue.)\n";

int Usage(const std::string& e) {
  std::fprintf(stderr, "glossy vocab: %s\n%s", e.c_str(), kUsage);
  return app::kExitUsage;
}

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
  std::vector<float> descriptors;
  for (const std::string& path : inputs) {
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
  std::printf("{\"output\":\"%s\",\"clouds\":%zu,\"descriptors\":%zu,\"words\":%zu,\"seed\":%llu}\n",
              output.c_str(), inputs.size(), descriptors.size() / features::kShotSize, v->size(),
              static_cast<unsigned long long>(v->seed()));
  return app::kExitOk;
}

}  // namespace glossy::tools
