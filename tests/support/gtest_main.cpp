// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include "temp_path.hpp"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  if (rc == 0) glossy::testing::RemoveTestTempDir();
  return rc;
}
