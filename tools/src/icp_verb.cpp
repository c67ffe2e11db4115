// SPDX-License-Identifier: MIT
// glossy icp SOURCE TARGET: align two point clouds and print one JSON line.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "features/cloud_bundle.hpp"
#include "features/point_cloud_io.hpp"
#include "firmware_app/number_option.hpp"
#include "registration/icp.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy icp SOURCE.(pcd|ply) TARGET.(pcd|ply) [--max-corr D] [--max-iter N]\n"
    "                  [--point-to-plane]\n"
    "                  [--normal-radius R] [--trim F]\n"
    "Aligns SOURCE onto TARGET from the identity and prints the 4 x 4 transform (row-major,\n"
    "field transform), fitness (PCL's mean squared nearest-neighbour distance), inlier ratio,\n"
    "RMSE, converged and degenerate. Defaults: --max-corr 0.05, --max-iter 50; normals (for\n"
    "point-to-plane and the degeneracy test) over --normal-radius, by default 5 times the\n"
    "target's median point spacing. --max-corr and --normal-radius in (0, 1e4] m, --max-iter in\n"
    "[1, 1000000], --trim in (0, 1]. Both clouds are put on the target's origin (in double) and\n"
    "the transform is given in the files' coordinates, so results do not depend on where the\n"
    "clouds sit.\n";

int Usage(const std::string& message) { return UsageError("icp", message, kUsage); }

}  // namespace

int RunIcp(int argc, char** argv) {
  std::vector<std::string> files;
  registration::IcpOptions o;
  float normal_radius = 0;  // 0: from the target's point spacing
  const firmware_app::OptionRange<float> radius{0, features::kMaxRadius_m, true};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const char* value = i + 1 < argc ? argv[i + 1] : nullptr;
    Status parsed;
    // Stores the parsed value of the option in the type Align uses.
    auto take = [&](auto* out, auto range) {
      const auto v = firmware_app::ParseOption(a, value, range);
      ++i;
      if (v.ok()) *out = *v;
      parsed = v.status();
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    } else if (a == "--point-to-plane") {
      o.method = registration::IcpOptions::Method::kPointToPlane;
    } else if (a == "--max-corr") {
      take(&o.max_correspondence_m, radius);
    } else if (a == "--max-iter") {
      take(&o.max_iterations, firmware_app::OptionRange<int>{1, 1000000});
    } else if (a == "--normal-radius") {
      take(&normal_radius, radius);
    } else if (a == "--trim") {
      take(&o.trim_fraction, firmware_app::OptionRange<double>{0, 1, true});
    } else if (!a.empty() && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else {
      files.push_back(a);
    }
    if (!parsed.ok()) return Usage(parsed.c_str());
  }
  if (files.size() != 2) return Usage("expected SOURCE and TARGET");
  const Result<features::PointCloud> source = features::ReadPointCloud(files[0]);
  const Result<features::PointCloud> target = features::ReadPointCloud(files[1]);
  for (const auto* r : {&source, &target}) {
    if (!r->ok()) {
      std::fprintf(stderr, "glossy icp: %s\n", r->status().c_str());
      return firmware_app::kExitFailure;
    }
  }
  const std::size_t n = target->points.size();
  features::OwnedCloudBundle bundle(n, 0);
  Status s = bundle.status();
  if (s.ok()) s = bundle->SetPoints(target->points);
  if (!s.ok()) {
    std::fprintf(stderr, "glossy icp: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  const features::KdTree& tree = bundle->tree();
  if (normal_radius == 0) {
    // 5 × the median nearest-neighbour spacing over up to 1000 target points.
    std::vector<float> spacing;
    alloc::InlineVector<std::uint32_t, 2> idx;
    alloc::InlineVector<float, 2> d2;
    for (std::size_t i = 0; i < n; i += std::max<std::size_t>(1, n / 1000)) {
      tree.Nearest(target->points[i], 2, idx, d2);
      if (d2.size() == 2) spacing.push_back(std::sqrt(d2[1]));
    }
    std::nth_element(spacing.begin(),
                     spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                     spacing.end());
    normal_radius = spacing.empty() ? 0.1f
                                    : std::clamp(5.0f * spacing[spacing.size() / 2], 1e-6f,
                                                 features::kMaxRadius_m);
  }
  if (Status ns = bundle->ComputeNormals(normal_radius, target->viewpoint); !ns.ok()) {
    std::fprintf(stderr, "glossy icp: %s\n", ns.c_str());
    return firmware_app::kExitFailure;
  }
  // The source on the target's origin (shifted in double); the result back in file coordinates.
  const Eigen::Vector3d& origin = target->origin;
  const std::vector<Eigen::Vector3f> source_points = features::PointsRelativeTo(*source, origin);
  Result<registration::IcpResult> r = registration::Align(source_points, tree, bundle->normals(),
                                                          registration::Mat4::Identity(), o);
  if (!r.ok()) {
    std::fprintf(stderr, "glossy icp: %s\n", r.status().c_str());
    return firmware_app::kExitFailure;
  }
  r->transform = registration::AbsoluteTransform(r->transform, origin);
  std::printf("{\"source\":\"%s\",\"target\":\"%s\",\"method\":\"%s\",\"transform\":[",
              files[0].c_str(), files[1].c_str(),
              o.method == registration::IcpOptions::Method::kPointToPlane ? "point_to_plane"
                                                                          : "point_to_point");
  for (int i = 0; i < 16; ++i) std::printf("%s%.12g", i ? "," : "", r->transform(i / 4, i % 4));
  std::printf(
      "],\"fitness\":%.9g,\"inlier_ratio\":%.6f,\"rmse\":%.9g,\"iterations\":%d,"
      "\"converged\":%s,\"degenerate\":%s,\"min_eigenvalue\":%.6g,\"normal_radius\":%.6g,"
      "\"origin_m\":[%.17g,%.17g,%.17g]}\n",
      r->fitness, r->inlier_ratio, r->rmse, r->iterations, r->converged ? "true" : "false",
      r->degenerate ? "true" : "false", r->eigenvalues[0], static_cast<double>(normal_radius),
      origin.x(), origin.y(), origin.z());
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
