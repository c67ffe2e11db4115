// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "alloc/status.hpp"

namespace glossy::features {

/// Readers centre a cloud whose coordinates reach beyond this (|x|, |y| or |z| in m): float
/// resolution there is 7.6 µm, and survey coordinates (UTM, 10 km) would lose millimetres.
inline constexpr double kCentreBeyond_m = 64;

/// A point cloud read from a file: positions relative to `origin` and the sensor pose of its
/// VIEWPOINT line. The file's coordinates are origin + point, added in double; readers set the
/// origin to the bounding box's centre rounded to whole metres when the cloud reaches beyond
/// kCentreBeyond_m, else to zero (so small clouds are held exactly as in the file).
struct PointCloud {
  std::vector<Eigen::Vector3f> points;                  ///< Relative to `origin`.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();     ///< Subtracted in double before narrowing.
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();  ///< Sensor origin (normals face it),
                                                        ///< relative to `origin`.
  Eigen::Quaternionf viewpoint_orientation = Eigen::Quaternionf::Identity();
};

/// The points of `cloud` re-expressed relative to `origin` (the shift added in double, then
/// narrowed): puts two clouds on one common origin, e.g. an ICP source on its target's.
[[nodiscard]] std::vector<Eigen::Vector3f> PointsRelativeTo(const PointCloud& cloud,
                                                            const Eigen::Vector3d& origin);

/// Reads a PCD file (DATA ascii, binary or binary_compressed; x, y, z as F4 or F8, read in
/// double and centred as PointCloud says; other fields skipped), a regular file of at most
/// io::kMaxGeometryFileBytes. Errors name the file and the header line or the byte offset:
/// missing or inconsistent header fields, wrong counts, data too short for POINTS (before any
/// memory is set aside; compressed data can stand for at most 88 times its size, LZF's largest
/// expansion), truncated or corrupt data, non-finite points, an empty cloud.
[[nodiscard]] Result<PointCloud> ReadPcd(const std::string& path);

/// Reads the vertices of a PLY file through io::ParsePly (ascii, binary little or big endian;
/// x, y, z of any scalar type, read in double and centred as PointCloud says; later elements
/// not read). Errors name the file and the header line, the data line or the byte offset.
[[nodiscard]] Result<PointCloud> ReadPly(const std::string& path);

/// ReadPcd or ReadPly by the file's extension (.pcd, .ply); other extensions are an error.
[[nodiscard]] Result<PointCloud> ReadPointCloud(const std::string& path);

}  // namespace glossy::features
