#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The main job: installs dependencies, builds, and starts glossyd on the embedded default
# configuration. Extra arguments go to glossyd (e.g. --set memory.budget_bytes=1000).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
exec ./build/firmware_app/glossyd "$@"
