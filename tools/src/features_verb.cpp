// SPDX-License-Identifier: MIT
// glossy features IN.(pcd|ply): normals, Harris3D keypoints and SHOT352 as CSV files.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "features/harris.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"
#include "firmware_app/number_option.hpp"
#include "tools/cloud_features.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy features IN.(pcd|ply) --normal-radius R --shot-radius R --harris-radius R\n"
    "         --harris-threshold T [--harris-method harris|noble|lowe|tomasi|curvature]\n"
    "         [--shot-at keypoints|all] -o PREFIX\n"
    "Writes PREFIX.normals.csv (x,y,z,nx,ny,nz,curvature; normals face the file's VIEWPOINT),\n"
    "PREFIX.keypoints.csv (x,y,z,response,index) and PREFIX.shot.csv (index, then 352 values;\n"
    "nan where the descriptor is invalid), and prints one JSON summary line. Radii in (0, 1e4] m.\n"
    "Positions are in the file's coordinates (a cloud far from 0 is processed about its centre,\n"
    "the summary's origin_m).\n";

double D(float x) { return static_cast<double>(x); }

// Prints a position in the file's coordinates: the cloud's origin added back in double.
void PrintPosition(std::FILE* f, const Eigen::Vector3d& origin, const Eigen::Vector3f& p) {
  if (origin.isZero()) {
    std::fprintf(f, "%.9g,%.9g,%.9g", D(p.x()), D(p.y()), D(p.z()));
  } else {
    const Eigen::Vector3d q = origin + p.cast<double>();
    std::fprintf(f, "%.12g,%.12g,%.12g", q.x(), q.y(), q.z());
  }
}

int Usage(const std::string& message) { return UsageError("features", message, kUsage); }

std::FILE* Open(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) std::fprintf(stderr, "glossy features: %s: cannot create\n", path.c_str());
  return f;
}

bool Close(std::FILE* f, const std::string& path) {
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    std::fprintf(stderr, "glossy features: %s: write failed\n", path.c_str());
    return false;
  }
  return true;
}

}  // namespace

int RunFeatures(int argc, char** argv) {
  std::string input, prefix, shot_at = "keypoints";
  float normal_radius = 0, shot_radius = 0, harris_radius = 0, threshold = 0;
  bool have_threshold = false;
  features::HarrisOptions harris;
  const firmware_app::OptionRange<float> radius{0, features::kMaxRadius_m, true};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    // Parses the option's value into *out in the float the computation uses.
    auto number = [&](float* out, firmware_app::OptionRange<float> range) -> Status {
      const Result<float> v = firmware_app::ParseOption(a, value(), range);
      if (!v.ok()) return v.status();
      *out = *v;
      return Status::Ok();
    };
    Status parsed;
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    } else if (a == "--normal-radius") {
      parsed = number(&normal_radius, radius);
    } else if (a == "--shot-radius") {
      parsed = number(&shot_radius, radius);
    } else if (a == "--harris-radius") {
      parsed = number(&harris_radius, radius);
    } else if (a == "--harris-threshold") {
      parsed = number(&threshold, {-INFINITY, INFINITY});
      have_threshold = true;
    } else if (a == "--harris-method") {
      const char* v = value();
      const std::string m = v ? v : "";
      if (m == "harris")
        harris.method = features::HarrisMethod::kHarris;
      else if (m == "noble")
        harris.method = features::HarrisMethod::kNoble;
      else if (m == "lowe")
        harris.method = features::HarrisMethod::kLowe;
      else if (m == "tomasi")
        harris.method = features::HarrisMethod::kTomasi;
      else if (m == "curvature")
        harris.method = features::HarrisMethod::kCurvature;
      else
        return Usage("--harris-method takes harris, noble, lowe, tomasi or curvature");
    } else if (a == "--shot-at") {
      const char* v = value();
      shot_at = v ? v : "";
      if (shot_at != "keypoints" && shot_at != "all")
        return Usage("--shot-at takes keypoints or all");
    } else if (a == "-o") {
      const char* v = value();
      if (!v) return Usage("-o needs a prefix");
      prefix = v;
    } else if (!a.empty() && a[0] == '-') {
      return Usage("unknown option '" + a + "'");
    } else if (input.empty()) {
      input = a;
    } else {
      return Usage("unexpected argument '" + a + "'");
    }
    if (!parsed.ok()) return Usage(parsed.c_str());
  }
  if (input.empty() || prefix.empty() || normal_radius == 0 || shot_radius == 0 ||
      harris_radius == 0 || !have_threshold) {
    return Usage(
        "IN, -o, --normal-radius, --shot-radius, --harris-radius and --harris-threshold are "
        "required");
  }
  const auto t0 = std::chrono::steady_clock::now();
  Result<features::PointCloud> loaded = features::ReadPointCloud(input);
  if (!loaded.ok()) {
    std::fprintf(stderr, "glossy features: %s\n", loaded.status().c_str());
    return firmware_app::kExitFailure;
  }
  harris.radius = harris_radius;
  harris.threshold = threshold;
  CloudFeatures f(std::move(loaded).value());
  const Status s = f.Compute(normal_radius, harris);
  if (!s.ok()) {
    std::fprintf(stderr, "glossy features: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  const auto t1 = std::chrono::steady_clock::now();
  const auto& pts = f.cloud().points;
  const Eigen::Vector3d& origin = f.cloud().origin;
  const std::size_t n = pts.size();
  const auto& normals = f.normals();
  const auto& keypoints = f.keypoints();
  const std::string normals_path = prefix + ".normals.csv",
                    keypoints_path = prefix + ".keypoints.csv", shot_path = prefix + ".shot.csv";
  std::FILE* fn = Open(normals_path);
  if (!fn) return firmware_app::kExitFailure;
  std::size_t valid_normals = 0;
  std::fprintf(fn, "x,y,z,nx,ny,nz,curvature\n");
  for (std::size_t i = 0; i < n; ++i) {
    const features::Normal& nm = normals[i];
    valid_normals += nm.valid ? 1 : 0;
    PrintPosition(fn, origin, pts[i]);
    if (nm.valid) {
      std::fprintf(fn, ",%.9g,%.9g,%.9g,%.9g\n", D(nm.n.x()), D(nm.n.y()), D(nm.n.z()),
                   D(nm.curvature));
    } else {
      std::fputs(",nan,nan,nan,nan\n", fn);
    }
  }
  if (!Close(fn, normals_path)) return firmware_app::kExitFailure;
  std::FILE* fk = Open(keypoints_path);
  if (!fk) return firmware_app::kExitFailure;
  std::fprintf(fk, "x,y,z,response,index\n");
  for (const features::Keypoint& k : keypoints) {
    PrintPosition(fk, origin, k.position);
    std::fprintf(fk, ",%.9g,%u\n", D(k.response), k.index);
  }
  if (!Close(fk, keypoints_path)) return firmware_app::kExitFailure;
  std::FILE* fs = Open(shot_path);
  if (!fs) return firmware_app::kExitFailure;
  std::size_t computed = 0, valid = 0;
  auto write_shot = [&](std::uint32_t index, const Eigen::Vector3f& centre) {
    features::ShotDescriptor d;
    const bool ok = f.Shot(centre, shot_radius, d);
    ++computed;
    valid += ok ? 1 : 0;
    std::fprintf(fs, "%u", index);
    for (std::size_t k = 0; k < features::kShotSize; ++k) {
      if (ok) {
        std::fprintf(fs, ",%.9g", D(d[k]));
      } else {
        std::fputs(",nan", fs);
      }
    }
    std::fputc('\n', fs);
  };
  if (shot_at == "all") {
    for (std::uint32_t i = 0; i < n; ++i) write_shot(i, pts[i]);
  } else {
    for (const features::Keypoint& k : keypoints) write_shot(k.index, k.position);
  }
  if (!Close(fs, shot_path)) return firmware_app::kExitFailure;
  const auto t3 = std::chrono::steady_clock::now();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf(
      "{\"input\":\"%s\",\"points\":%zu,\"valid_normals\":%zu,\"keypoints\":%zu,\"shot_computed\":%"
      "zu,"
      "\"shot_valid\":%zu,\"normals_and_keypoints_ms\":%.3f,\"shot_and_write_ms\":%.3f,"
      "\"origin_m\":[%.17g,%.17g,%.17g]}\n",
      input.c_str(), n, valid_normals, keypoints.size(), computed, valid, ms(t0, t1), ms(t1, t3),
      origin.x(), origin.y(), origin.z());
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
