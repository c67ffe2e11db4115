#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The main job: installs dependencies, builds, and flies the default mission: `ours` (Algorithm
# 1) in the simulated tank, seed 1, 25 submaps, in lockstep. Its outputs go to out/mission (or
# $GLOSSY_OUT): maps, trajectories, pose graph, events and metrics (docs/mission-outputs.md).
# Extra arguments go to glossyd and override the defaults (e.g. --method dead_reckoning,
# --world config/worlds/harbour.json, --set memory.budget_bytes=1000).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
out="${GLOSSY_OUT:-out/mission}"
echo "run.sh: flying the default mission; outputs in $out (docs/mission-outputs.md)" >&2
exec ./build/firmware_app/glossyd --hal sim --out "$out" "$@"
