// SPDX-License-Identifier: MIT
// SHOT local reference frame and descriptor, following the definition PCL implements (and so
// its published test values): see docs/features.md.
#include "features/shot.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace glossy::features {
namespace {

constexpr int kCosineBins = 10;  // 11 slots per volume: 0 … 10
constexpr int kSlots = kCosineBins + 1;
constexpr int kVolumes = 32;
constexpr double kPi = std::numbers::pi;

// Neighbours of `centre` within `radius` with their float squared distances.
void Neighbours(const KdTree& tree, const Eigen::Vector3f& centre, float radius, ShotScratch& s) {
  s.indices.Clear();
  s.sq_dists.Clear();
  tree.RadiusSearch(centre, radius, s.indices);
  const auto pts = tree.points();
  for (std::uint32_t i : s.indices) (void)s.sq_dists.PushBack((pts[i] - centre).squaredNorm());
}

// Orients `a` towards the majority of the offsets; an exact tie is broken by the 5 offsets
// around the median distance (`order` is filled with the distance order only then).
void Disambiguate(ShotScratch& s, Eigen::Vector3d& a) {
  const auto& v = s.offsets;
  const auto n = static_cast<long>(v.size());
  long positive = 0;
  for (const Eigen::Vector3d& d : v) positive += d.dot(a) >= 0 ? 1 : 0;
  const long balance = 2 * positive - n;
  if (balance < 0) {
    a = -a;
  } else if (balance == 0) {
    auto& order = s.order;
    order.Clear();
    for (std::uint32_t k = 0; k < v.size(); ++k) (void)order.PushBack(k);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t x, std::uint32_t y) {
      return s.offset_sq[x] < s.offset_sq[y];
    });
    const long m = n / 2;
    int strict = 0;
    for (long k = m - 2; k <= m + 2; ++k)
      strict += v[order[static_cast<std::size_t>(k)]].dot(a) > 0 ? 1 : 0;
    if (strict < 3) a = -a;
  }
}

// The frame from the neighbourhood in scratch.indices / sq_dists.
LocalFrame FrameFromNeighbours(const KdTree& surface, const Eigen::Vector3f& centre, float radius,
                               ShotScratch& scratch) {
  LocalFrame frame;
  const auto pts = surface.points();
  auto& v = scratch.offsets;
  v.Clear();
  scratch.offset_sq.Clear();
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  double weight_sum = 0;
  for (std::size_t k = 0; k < scratch.indices.size(); ++k) {
    const Eigen::Vector3f& p = pts[scratch.indices[k]];
    if (p == centre) continue;  // the centre itself (and exact duplicates of it)
    const Eigen::Vector3d d = (p - centre).cast<double>();
    const double w =
        static_cast<double>(radius) - std::sqrt(static_cast<double>(scratch.sq_dists[k]));
    M.noalias() += w * d * d.transpose();
    weight_sum += w;
    (void)v.PushBack(d);
    (void)scratch.offset_sq.PushBack(scratch.sq_dists[k]);
  }
  if (v.size() < 5 || !(weight_sum > 0)) return frame;
  M /= weight_sum;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(M);
  if (eig.info() != Eigen::Success || !eig.eigenvalues().allFinite()) return frame;
  Eigen::Vector3d x = eig.eigenvectors().col(2);
  Eigen::Vector3d z = eig.eigenvectors().col(0);
  Disambiguate(scratch, x);
  Disambiguate(scratch, z);
  frame.x = x.cast<float>();
  frame.z = z.cast<float>();
  frame.y = frame.z.cross(frame.x);
  frame.valid = frame.x.allFinite() && frame.z.allFinite();
  return frame;
}

bool ShotFromNeighbours(const KdTree& surface, std::span<const Normal> surface_normals,
                        const Eigen::Vector3f& centre, const LocalFrame& frame, float radius,
                        ShotScratch& scratch, ShotDescriptor& out);

}  // namespace

LocalFrame ComputeShotFrame(const KdTree& surface, const Eigen::Vector3f& centre, float radius,
                            ShotScratch& scratch) {
  if (!centre.allFinite() || !CheckRadius(radius, "shot radius").ok()) return LocalFrame{};
  Neighbours(surface, centre, radius, scratch);
  return FrameFromNeighbours(surface, centre, radius, scratch);
}

bool ComputeShotAndFrame(const KdTree& surface, std::span<const Normal> surface_normals,
                         const Eigen::Vector3f& centre, float radius, ShotScratch& scratch,
                         LocalFrame& frame, ShotDescriptor& out) {
  if (!centre.allFinite() || !CheckRadius(radius, "shot radius").ok()) return false;
  Neighbours(surface, centre, radius, scratch);
  frame = FrameFromNeighbours(surface, centre, radius, scratch);
  return ShotFromNeighbours(surface, surface_normals, centre, frame, radius, scratch, out);
}

bool ComputeShot(const KdTree& surface, std::span<const Normal> surface_normals,
                 const Eigen::Vector3f& centre, const LocalFrame& frame, float radius,
                 ShotScratch& scratch, ShotDescriptor& out) {
  if (!frame.valid || !centre.allFinite() || !CheckRadius(radius, "shot radius").ok()) return false;
  Neighbours(surface, centre, radius, scratch);
  return ShotFromNeighbours(surface, surface_normals, centre, frame, radius, scratch, out);
}

namespace {

bool ShotFromNeighbours(const KdTree& surface, std::span<const Normal> surface_normals,
                        const Eigen::Vector3f& centre, const LocalFrame& frame, float radius,
                        ShotScratch& scratch, ShotDescriptor& out) {
  if (!frame.valid) return false;
  GLOSSY_ASSERT(surface_normals.size() == surface.size(), "%zu normals for %zu surface points",
                surface_normals.size(), surface.size());
  if (scratch.indices.size() < 5) return false;
  const auto pts = surface.points();
  const double R = static_cast<double>(radius);
  std::array<float, kVolumes * kSlots> h{};
  auto add = [&h](int volume, int slot, double w) {
    h[static_cast<std::size_t>(volume * kSlots + slot)] += static_cast<float>(w);
  };
  for (std::size_t k = 0; k < scratch.indices.size(); ++k) {
    const std::uint32_t j = scratch.indices[k];
    const Normal& nj = surface_normals[j];
    if (!nj.valid) continue;
    // Cosine of the normal with the frame's z, as a fractional bin in [0, 10].
    const double cos_theta = std::clamp(static_cast<double>(nj.n.dot(frame.z)), -1.0, 1.0);
    const double bin = (1.0 + cos_theta) * kCosineBins / 2.0;
    const double dist = std::sqrt(static_cast<double>(scratch.sq_dists[k]));
    if (dist < 1e-15) continue;  // the centre itself
    const Eigen::Vector3f delta = pts[j] - centre;
    double x = static_cast<double>(delta.dot(frame.x));
    double y = static_cast<double>(delta.dot(frame.y));
    double z = static_cast<double>(delta.dot(frame.z));
    if (std::abs(x) < 1e-30) x = 0;
    if (std::abs(y) < 1e-30) y = 0;
    if (std::abs(z) < 1e-30) z = 0;
    // Azimuth sector 0…7 (of width π/4 from −π) by sign and magnitude tests.
    const int bit4 = (y > 0 || (y == 0 && x < 0)) ? 1 : 0;
    const int bit3 = (x > 0 || (x == 0 && y > 0)) ? 1 - bit4 : bit4;
    const int half = (x * y > 0 || x == 0) ? (std::abs(x) < std::abs(y) ? 1 : 0)
                                           : (std::abs(x) > std::abs(y) ? 1 : 0);
    const int sector = 4 * bit4 + 2 * bit3 + half;
    const int outer = dist > R / 2 ? 1 : 0;
    const int up = z > 0 ? 1 : 0;
    const int volume = 4 * sector + 2 * outer + up;

    const int own = static_cast<int>(std::floor(bin + 0.5));
    const double frac = bin - own;
    double w = 1.0 - std::abs(frac);
    // Cosine neighbour (wraps 9 → 0; slot 10 only ever receives its own votes).
    if (frac > 0) {
      add(volume, (own + 1) % kCosineBins, frac);
    } else {
      add(volume, (own - 1 + kCosineBins) % kCosineBins, -frac);
    }
    // Radial: between the inner and outer shell (at R/2), centres at R/4 and 3R/4.
    if (outer) {
      const double g = (dist - 3 * R / 4) / (R / 2);
      if (dist > 3 * R / 4) {
        w += 1 - g;
      } else {
        w += 1 + g;
        add(volume - 2, own, -g);
      }
    } else {
      const double g = (dist - R / 4) / (R / 2);
      if (dist < R / 4) {
        w += 1 + g;
      } else {
        w += 1 - g;
        add(volume + 2, own, g);
      }
    }
    // Elevation: upper and lower half, centres at π/4 and 3π/4 from the frame's z.
    const double theta = std::acos(std::clamp(z / dist, -1.0, 1.0));
    if (theta > kPi / 2 || (std::abs(theta - kPi / 2) < 1e-30 && z <= 0)) {
      const double e = (theta - 3 * kPi / 4) / (kPi / 2);
      if (theta > 3 * kPi / 4) {
        w += 1 - e;
      } else {
        w += 1 + e;
        add(volume + 1, own, -e);
      }
    } else {
      const double e = (theta - kPi / 4) / (kPi / 2);
      if (theta < kPi / 4) {
        w += 1 + e;
      } else {
        w += 1 - e;
        add(volume - 1, own, e);
      }
    }
    // Azimuth: towards the neighbouring sector, wrapping from 7 to 0.
    if (x != 0 || y != 0) {
      const double phi = std::atan2(y, x);
      const double a = std::clamp((phi - (-7 * kPi / 8 + sector * kPi / 4)) / (kPi / 4), -0.5, 0.5);
      if (a > 0) {
        w += 1 - a;
        add((volume + 4) % kVolumes, own, a);
      } else {
        w += 1 + a;
        add((volume - 4 + kVolumes) % kVolumes, own, -a);
      }
    }
    add(volume, own, w);
  }
  double norm2 = 0;
  for (float v : h) norm2 += static_cast<double>(v * v);
  const auto norm = static_cast<float>(std::sqrt(norm2));
  if (!(norm > 0)) return false;
  for (std::size_t i = 0; i < kShotSize; ++i) out[i] = h[i] / norm;
  return true;
}

}  // namespace

}  // namespace glossy::features
