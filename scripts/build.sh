#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Configures and builds Glossy. Usage: scripts/build.sh [--sanitize]
# Build directory: build/ (or build-asan/ with --sanitize). -Werror is on when CI is set.
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=build
extra=()
if [ "${1:-}" = "--sanitize" ]; then
  build_dir=build-asan
  # The benchmark suites are timing code, measured in the normal build: left out here. Line
  # tables only (-g1): the sanitizers' reports keep file:line, the build is much lighter.
  extra+=(-DGLOSSY_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGLOSSY_BENCH=OFF
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG")
fi
werror=OFF
if [ -n "${CI:-}" ]; then werror=ON; fi

cmake -S . -B "$build_dir" -DGLOSSY_WERROR="$werror" "${extra[@]}" >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
