// SPDX-License-Identifier: MIT
#pragma once

#include <nlohmann/json.hpp>
#include <string_view>

#include "alloc/status.hpp"

namespace glossy::io {

/// Deepest nesting of arrays and objects a JSON input may have (the default configuration
/// nests 3 levels, worlds 4).
inline constexpr int kMaxJsonDepth = 64;

/// Parses `text` as one JSON document; `source` (a file name) starts every error message. Refuses,
/// with source:line:column or the JSON path (".objects[3].radius"): invalid JSON, nesting deeper
/// than kMaxJsonDepth, numbers outside the range of a double (1e999, a 400-digit integer), and a
/// key repeated within one object. Never throws.
[[nodiscard]] Result<nlohmann::json> ParseJson(std::string_view text, std::string_view source);

/// The 1-based "line:column" of byte `offset` in `text`.
[[nodiscard]] std::string LineColumn(std::string_view text, std::size_t offset);

}  // namespace glossy::io
