// SPDX-License-Identifier: MIT
// The one PLY reader (world meshes and point clouds): ascii, binary_little_endian and
// binary_big_endian, bounded so that a hostile file can take neither unbounded memory nor time.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "alloc/status.hpp"

namespace glossy::io {

/// Most vertices a face (a PLY face list or an OBJ `f` line) may have; longer faces are refused.
inline constexpr std::size_t kMaxFaceVertices = 64;
/// Most triangles a mesh may have after fan triangulation (a face of n vertices gives n − 2).
/// The simulator keeps about 170 bytes per triangle (corners, BVH), so ~0.7 GB at the limit.
inline constexpr std::size_t kMaxMeshTriangles = std::size_t{1} << 22;
/// Most vertices a PLY file may declare when its vertices are read (32 bytes each, as double
/// positions and float normals, so 2 GiB at the limit).
inline constexpr std::size_t kMaxPlyVertices = std::size_t{1} << 26;

/// What ReadPly keeps.
struct PlyReadOptions {
  bool faces = true;  ///< Read and triangulate the face element (false: not read).
};

/// The contents of a PLY file that Glossy uses.
struct PlyData {
  /// Vertex positions (x, y, z of any scalar type, held as double: float64 is not narrowed).
  std::vector<std::array<double, 3>> vertices;
  /// Vertex normals (nx, ny, nz), one per vertex when the vertex element has all three; else empty.
  std::vector<std::array<float, 3>> normals;
  /// The faces fan-triangulated (v0 vi vi+1), indices into `vertices`; empty when faces were not
  /// read or there are none.
  std::vector<std::array<std::uint32_t, 3>> triangles;
  bool has_face_element = false;  ///< The header declares an element "face".
};

/// Parses the PLY file held in `bytes`; `source` names it in errors. Accepts format ascii 1.0,
/// binary_little_endian 1.0 and binary_big_endian 1.0; any elements in any order (those other
/// than vertex and face are skipped), properties of every PLY scalar type (char … double, int8 …
/// float64), list properties with any integer count type. The vertex element needs x, y and z;
/// the face element a list "vertex_indices" (or "vertex_index") of an integer type. Bounds, each
/// refused with the place: every element count against the bytes left after the header (binary:
/// count × the smallest record; ascii: at least 2 bytes per value) before anything is allocated;
/// kMaxPlyVertices; faces of fewer than 3 or more than kMaxFaceVertices vertices (naming the
/// face's index); kMaxMeshTriangles; indices outside the vertex element; non-finite positions.
/// Errors name `source` and the line (header, ascii data) or the byte offset (binary data).
[[nodiscard]] Result<PlyData> ParsePly(std::string_view bytes, const std::string& source,
                                       const PlyReadOptions& options = {});

/// Reads a PLY file (a regular file of at most kMaxGeometryFileBytes, through ReadRegularFile)
/// and parses it as ParsePly; `what` names the kind of file in open errors ("mesh").
[[nodiscard]] Result<PlyData> ReadPly(const std::string& path, std::string_view what,
                                      const PlyReadOptions& options = {});

}  // namespace glossy::io
