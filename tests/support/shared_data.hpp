// SPDX-License-Identifier: MIT
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace glossy::testing {

/// Path of `relative` inside ../shared/data, or "" when the data set is absent.
inline std::string SharedDataPath(const std::string& relative) {
  const std::filesystem::path p = std::filesystem::path(GLOSSY_SHARED_DATA_DIR) / relative;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

}  // namespace glossy::testing

/// Skips the test with a clear message when ../shared/data/<relative> is absent; otherwise
/// declares `var` holding its path.
#define GLOSSY_REQUIRE_SHARED_DATA(var, relative)                                      \
  const std::string var = ::glossy::testing::SharedDataPath(relative);                 \
  if (var.empty()) {                                                                   \
    GTEST_SKIP() << "reference data " << (relative) << " not found under "             \
                 << GLOSSY_SHARED_DATA_DIR << " (../shared/data is absent); skipping"; \
  }
