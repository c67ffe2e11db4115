// SPDX-License-Identifier: MIT
#include "firmware_app/evaluation.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "alloc/arena.hpp"
#include "features/kdtree.hpp"
#include "geometry/projections.hpp"

namespace glossy::firmware_app {
namespace {

// Writes all of `data` to `fd`, retrying short writes and interrupted calls; false with errno
// set on failure.
bool WriteAll(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// Makes the rename durable: fsync of the directory that holds `path` (best effort: some file
// systems refuse fsync on directories, and the file itself is already on disk).
void SyncParentDirectory(const std::string& path) {
  const std::string parent = std::filesystem::path(path).parent_path().string();
  const int fd = ::open(parent.empty() ? "." : parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  (void)::close(fd);
}

// Appends printf-formatted text to `out`.
void Appendf(std::string& out, const char* format, ...) __attribute__((format(printf, 2, 3)));
void Appendf(std::string& out, const char* format, ...) {
  char buffer[256];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  if (n > 0) out.append(buffer, std::min(static_cast<std::size_t>(n), sizeof buffer - 1));
}

// Median (the mean of the two middle values when n is even) and p95 (the value at index
// ceil(0.95 n) − 1 of the sorted values) of `d`, which is reordered; n ≥ 1.
void MedianAndP95(std::vector<double>& d, double* median, double* p95) {
  const std::size_t n = d.size();
  const std::size_t k95 = (95 * n + 99) / 100 - 1;  // ceil(0.95 n) − 1 in integers
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k95), d.end());
  *p95 = d[k95];
  const std::size_t mid = n / 2;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(mid), d.end());
  const double upper = d[mid];
  if (n % 2 == 1) {
    *median = upper;
  } else {
    // After nth_element everything before `mid` is ≤ d[mid]: the lower middle is their maximum.
    const double lower = *std::max_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(mid));
    *median = 0.5 * (lower + upper);
  }
}

}  // namespace

Status WriteFileAtomically(const std::string& path, std::string_view content) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    return Status::Error(ErrorCode::kIoError, "%s: cannot create %s: %s", path.c_str(), tmp.c_str(),
                         std::strerror(e));
  }
  const char* step = "write";
  bool ok = WriteAll(fd, content.data(), content.size());
  if (ok) {
    step = "fsync";
    ok = ::fsync(fd) == 0;
  }
  int e = ok ? 0 : errno;
  if (::close(fd) != 0 && ok) {
    ok = false;
    step = "close";
    e = errno;
  }
  if (ok && std::rename(tmp.c_str(), path.c_str()) != 0) {
    ok = false;
    step = "rename";
    e = errno;
  }
  if (!ok) {
    (void)::unlink(tmp.c_str());
    return Status::Error(ErrorCode::kIoError, "%s: %s of %s failed: %s", path.c_str(), step,
                         tmp.c_str(), std::strerror(e));
  }
  SyncParentDirectory(path);
  return Status::Ok();
}

Status WriteTum(const std::string& path, std::span<const StampedPose> poses) {
  std::string text;
  text.reserve(poses.size() * 96);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const geometry::Pose3& p = poses[i].pose;
    if (!p.t.allFinite() || !p.R.allFinite()) {
      return Status::Error(ErrorCode::kInvalidArgument, "%s: pose %zu is not finite", path.c_str(),
                           i);
    }
    // The stamp in integer arithmetic: exact to the microsecond at any magnitude.
    const std::int64_t us = poses[i].stamp_us;
    const std::uint64_t magnitude =
        us < 0 ? 0 - static_cast<std::uint64_t>(us) : static_cast<std::uint64_t>(us);
    const Eigen::Quaterniond q = p.Quaternion();  // w ≥ 0
    Appendf(text, "%s%llu.%06llu %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", us < 0 ? "-" : "",
            static_cast<unsigned long long>(magnitude / 1000000),
            static_cast<unsigned long long>(magnitude % 1000000), p.t.x(), p.t.y(), p.t.z(), q.x(),
            q.y(), q.z(), q.w());
  }
  return WriteFileAtomically(path, text);
}

Status WritePointsPly(const std::string& path, std::span<const Eigen::Vector3f> points) {
  std::string data;
  Appendf(data,
          "ply\nformat binary_little_endian 1.0\nelement vertex %zu\nproperty float x\n"
          "property float y\nproperty float z\nend_header\n",
          points.size());
  const std::size_t header = data.size();
  data.resize(header + points.size() * 12);
  char* out = data.data() + header;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return Status::Error(ErrorCode::kInvalidArgument, "%s: point %zu is not finite", path.c_str(),
                           i);
    }
    for (int a = 0; a < 3; ++a) {
      std::uint32_t bits = std::bit_cast<std::uint32_t>(points[i][a]);
      if constexpr (std::endian::native == std::endian::big) {
        bits = ((bits & 0xFFU) << 24) | ((bits & 0xFF00U) << 8) | ((bits >> 8) & 0xFF00U) |
               (bits >> 24);
      }
      for (int b = 0; b < 4; ++b) *out++ = static_cast<char>((bits >> (8 * b)) & 0xFFU);
    }
  }
  return WriteFileAtomically(path, data);
}

Result<CloudError> CloudToCloud(std::span<const Eigen::Vector3f> estimated,
                                std::span<const Eigen::Vector3f> truth) {
  CloudError e;
  if (estimated.empty()) return e;
  if (truth.empty()) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "cloud-to-cloud: %zu estimated points but an empty ground-truth cloud",
                         estimated.size());
  }
  std::vector<std::byte> memory(features::KdTree::RequiredBytes(truth.size()));
  alloc::Arena arena(memory);
  features::KdTree tree;
  GLOSSY_RETURN_IF_ERROR(tree.Init(arena, truth.size()));
  GLOSSY_RETURN_IF_ERROR(tree.Build(truth));
  std::vector<double> d(estimated.size());
  double sum = 0;
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    std::uint32_t index = 0;
    float sq = 0;
    if (!tree.Nearest1(estimated[i], &index, &sq)) {
      return Status::Error(ErrorCode::kInvalidArgument, "cloud-to-cloud: empty kd-tree");
    }
    // The distance to the point found, in double (the tree compares in float).
    d[i] = (estimated[i].cast<double>() - truth[index].cast<double>()).norm();
    if (!std::isfinite(d[i])) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "cloud-to-cloud: estimated point %zu gives a non-finite distance", i);
    }
    sum += d[i];
    e.max_m = std::max(e.max_m, d[i]);
  }
  e.points = estimated.size();
  e.mean_m = sum / static_cast<double>(e.points);
  MedianAndP95(d, &e.median_m, &e.p95_m);
  return e;
}

double AteRmse(std::span<const StampedPose> estimated, std::span<const StampedPose> truth) {
  const std::size_t n = std::min(estimated.size(), truth.size());
  if (n == 0) return 0;
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += (estimated[i].pose.t - truth[i].pose.t).squaredNorm();
  return std::sqrt(sum / static_cast<double>(n));
}

LoopCheck CheckLoopClosure(const Eigen::Vector3d& measured_xyh, const geometry::Pose3& true_a,
                           const geometry::Pose3& true_b, double max_xy_m, double max_yaw_rad) {
  const geometry::Vec3 truth = geometry::RelativeXYH(true_a, true_b);
  LoopCheck c;
  c.xy_error_m = (measured_xyh.head<2>() - truth.head<2>()).norm();
  c.yaw_error_rad = std::fabs(geometry::WrapAngle(measured_xyh.z() - truth.z()));
  c.correct = c.xy_error_m < max_xy_m && c.yaw_error_rad < max_yaw_rad;
  return c;
}

LoopCheck CheckPartialLoopClosure(const Eigen::Vector3d& measured_xyh, const Eigen::Matrix3d& gamma,
                                  const geometry::Pose3& true_a, const geometry::Pose3& true_b,
                                  double max_xy_m, double max_yaw_rad) {
  const geometry::Vec3 truth = geometry::RelativeXYH(true_a, true_b);
  Eigen::Vector3d e = measured_xyh - truth;
  e.z() = geometry::WrapAngle(e.z());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (gamma + gamma.transpose()));
  for (int i = 0; i < 3; ++i) {
    if (!(eig.eigenvalues()[i] < 1.0))
      e -= eig.eigenvectors().col(i) * eig.eigenvectors().col(i).dot(e);
  }
  LoopCheck c;
  c.xy_error_m = e.head<2>().norm();
  c.yaw_error_rad = std::fabs(e.z());
  c.correct = c.xy_error_m < max_xy_m && c.yaw_error_rad < max_yaw_rad;
  return c;
}

}  // namespace glossy::firmware_app
