// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "alloc/status.hpp"

namespace glossy::features {

/// A point cloud read from a file: positions and the sensor pose of its VIEWPOINT line.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();  ///< Sensor origin (normals face it).
  Eigen::Quaternionf viewpoint_orientation = Eigen::Quaternionf::Identity();
};

/// Reads a PCD file (DATA ascii, binary or binary_compressed; x, y, z as F4 or F8; other
/// fields skipped). Errors name the file and the header line or the byte offset: missing or
/// inconsistent header fields, wrong counts, truncated or corrupt data, non-finite points, an
/// empty cloud.
[[nodiscard]] Result<PointCloud> ReadPcd(const std::string& path);

/// Reads a PLY file (format ascii 1.0, binary_little_endian 1.0 or binary_big_endian 1.0) of
/// vertices with float or double x, y, z (other vertex properties and later elements skipped;
/// list properties in the vertex element are refused). Errors name the file and the header
/// line or the byte offset.
[[nodiscard]] Result<PointCloud> ReadPly(const std::string& path);

/// ReadPcd or ReadPly by the file's extension (.pcd, .ply); other extensions are an error.
[[nodiscard]] Result<PointCloud> ReadPointCloud(const std::string& path);

}  // namespace glossy::features
