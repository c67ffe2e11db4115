#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Regenerates the default vocabulary, config/vocabulary/default.vocab (Table III: k = 50), from
# scripted surveys of every world under config/worlds/, recorded with seeds from 1001 up
# (tests and evaluation use seeds 1-100), and described with the "features" block of
# config/default.json. Deterministic: a rerun writes the same bytes (docs/features.md,
# "Submap features and the default vocabulary").
#
#   scripts/make_vocabulary.sh [OUTPUT]     (default config/vocabulary/default.vocab)
#
# GLOSSY names the glossy binary (default build/tools/glossy); build it first.
set -euo pipefail
export LC_ALL=C

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
glossy="${GLOSSY:-$root/build/tools/glossy}"
out="${1:-$root/config/vocabulary/default.vocab}"
config="$root/config/default.json"
if [[ ! -x "$glossy" ]]; then
  echo "make_vocabulary: $glossy is not built (cmake --build build --target glossy)" >&2
  exit 1
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$root"

# The tank's depth sweep: 16 waypoints on a circle of 0.4 m about the tank's centre, alternating
# between 0.5 m and 1.8 m deep, the heading turning three times as fast as the position, so the
# vertical fan sweeps the walls, the floor's edge and the objects from several depths and
# headings, as the mission's next-best-view paths do (the perimeter and lawnmower surveys stay at
# the start depth and mostly see walls). The centre column is the tank's open water: every object
# stands 1.4 m or more from the centre. If the sweep collides, the world has changed and the
# sweep must be revised, so a collision stops the script.
cat >"$work/tank_sweep.json" <<'EOF'
{"speed_mps": 0.3, "waypoints": [
  [0.4, 0.0, 0.5, 0.0], [0.37, 0.153, 1.8, 67.5], [0.283, 0.283, 0.5, 135.0],
  [0.153, 0.37, 1.8, -157.5], [0.0, 0.4, 0.5, -90.0], [-0.153, 0.37, 1.8, -22.5],
  [-0.283, 0.283, 0.5, 45.0], [-0.37, 0.153, 1.8, 112.5], [-0.4, 0.0, 0.5, -180.0],
  [-0.37, -0.153, 1.8, -112.5], [-0.283, -0.283, 0.5, -45.0], [-0.153, -0.37, 1.8, 22.5],
  [0.0, -0.4, 0.5, 90.0], [0.153, -0.37, 1.8, 157.5], [0.283, -0.283, 0.5, -135.0],
  [0.37, -0.153, 1.8, -67.5], [0.4, 0.0, 0.5, 0.0]]}
EOF

# survey speed_mps duration_s seed, per world. Every world gets the same seeds, so one world's
# logs do not change when another world is added.
surveys=(
  "perimeter 0.25 150 1001"
  "perimeter 0.5 150 1002"
  "lawnmower 0.25 150 1003"
  "lawnmower 0.5 150 1004"
)
logs=()
for world in config/worlds/*.json; do
  name="$(basename "$world" .json)"
  list=("${surveys[@]}")
  if [[ "$name" == tank ]]; then list+=("$work/tank_sweep.json 0.3 240 1005"); fi
  for entry in "${list[@]}"; do
    read -r survey speed duration seed <<<"$entry"
    log="$work/${name}_${seed}.log"
    "$glossy" sim --config "$config" --world "$world" --survey "$survey" --speed "$speed" \
      --duration "$duration" --seed "$seed" --record "$log" >"$work/sim.json"
    collisions="$(grep -o '"collisions":[0-9]*' "$work/sim.json" | cut -d: -f2)"
    echo "make_vocabulary: $name $(basename "$survey" .json) at $speed m/s, ${duration} s," \
      "seed $seed: $collisions collisions" >&2
    if [[ "$survey" == "$work/tank_sweep.json" && "$collisions" != 0 ]]; then
      echo "make_vocabulary: the tank sweep collides: $world has changed; revise the sweep" >&2
      exit 1
    fi
    logs+=("$log")
  done
done

mkdir -p "$(dirname "$out")"
"$glossy" vocab build "${logs[@]}" --config "$config" --words 50 --seed 1 -o "$out"
sha256sum "$out" >&2
