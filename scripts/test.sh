#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs dependencies, builds, and runs every test through CTest.
# Usage: scripts/test.sh [--sanitize] [extra ctest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

build_dir=build
if [ "${1:-}" = "--sanitize" ]; then
  build_dir=build-asan
  bash scripts/build.sh --sanitize
  shift
  # The slow end-to-end tests (label system) already ran in the normal build; under the
  # sanitizers they would take ten times as long and check nothing new. Nor do the checks of
  # the sources themselves (format, layers), which do not depend on the build.
  set -- -LE system -E '^(format|layers)\.check$' "$@"
else
  bash scripts/build.sh
fi
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" "$@"
