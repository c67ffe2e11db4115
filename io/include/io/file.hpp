// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "alloc/status.hpp"

namespace glossy::io {

/// Largest configuration, world or survey file read (JSON text).
inline constexpr std::uint64_t kMaxJsonFileBytes = 16ull << 20;
/// Largest point-cloud or mesh file read (PCD, PLY, OBJ).
inline constexpr std::uint64_t kMaxGeometryFileBytes = 1ull << 30;
/// Largest pose-graph file read (g2o text; ~70 bytes make the shortest edge line and a parsed
/// edge holds ~400, so the parse holds at most ~6x this; the public benchmarks are under 10 MB).
inline constexpr std::uint64_t kMaxPoseGraphFileBytes = 64ull << 20;
/// Largest vocabulary file read.
inline constexpr std::uint64_t kMaxVocabularyFileBytes = 64ull << 20;
/// No bound on the size: for files read as a stream with bounded memory (logs).
inline constexpr std::uint64_t kUnbounded = ~0ull;

/// Opens `path` for binary reading when it names a regular file (symbolic links followed) of at
/// most `max_bytes`; `what` names the kind of file in the error ("point-cloud"). Directories,
/// devices, FIFOs and sockets are refused without reading or blocking. The caller closes the file.
[[nodiscard]] Result<std::FILE*> OpenRegularFile(const std::string& path, std::uint64_t max_bytes,
                                                 std::string_view what);

/// Reads the whole of a regular file of at most `max_bytes` (as OpenRegularFile); the memory used
/// is the file's size.
[[nodiscard]] Result<std::string> ReadRegularFile(const std::string& path, std::uint64_t max_bytes,
                                                  std::string_view what);

/// Returns `text` cut to at most `max_chars` characters, with "..." and the full length appended
/// when cut, for quoting input in error messages.
[[nodiscard]] std::string Abbreviate(std::string_view text, std::size_t max_chars = 60);

}  // namespace glossy::io
