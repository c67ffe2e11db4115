// SPDX-License-Identifier: MIT
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace glossy::testing {

/// This test process's own directory under the temporary directory. ctest runs each test case
/// as its own process and several at once (-j), so fixed file names there race; the process id
/// keeps concurrent cases (and concurrent builds) apart.
inline std::filesystem::path TestTempDirPath() {
  return std::filesystem::temp_directory_path() / ("glossy_test_" + std::to_string(::getpid()));
}

/// TestTempDirPath(), created empty on first use (a failed run's directory under a reused
/// process id is removed first).
inline std::filesystem::path TestTempDir() {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    std::filesystem::remove_all(TestTempDirPath(), ec);
    std::filesystem::create_directories(TestTempDirPath());
    return TestTempDirPath();
  }();
  return dir;
}

/// A file (or directory) name inside TestTempDir().
inline std::filesystem::path TempPath(const std::string& name) { return TestTempDir() / name; }

/// Removes TestTempDir() if this process made one (tests/support/gtest_main.cpp, after a
/// passing run; a failing run keeps its files for inspection).
inline void RemoveTestTempDir() {
  std::error_code ec;
  std::filesystem::remove_all(TestTempDirPath(), ec);
}

}  // namespace glossy::testing
