#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer targets (clang, ASan + UBSan, build-fuzz/) and runs each for a bounded
# time from seeds made of valid inputs (made with build/tools/glossy: run scripts/build.sh first).
# Usage: scripts/fuzz.sh [seconds per target] [target...]
# (default 20 s each; the log reader gets three times as long). A crash, a leak, an input that
# takes over 10 s or a process over 2 GiB is a finding: libFuzzer exits non-zero and so does this.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(log_reader config world survey mesh cloud g2o vocabulary checkpoint status_server)
fi

CC=clang CXX=clang++ cmake -S . -B build-fuzz -DGLOSSY_FUZZ=ON -DGLOSSY_SANITIZE=ON \
  -DGLOSSY_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" \
  >/dev/null
cmake --build build-fuzz -j "$(nproc)" --target "${targets[@]/%/_fuzz}"

work=$(mktemp -d)
trap 'rm -rf "$work" /dev/shm/glossy_fuzz_*' EXIT
data=../shared/data
seed() { mkdir -p "$work/$1/seed" "$work/$1/corpus"; echo "$work/$1/seed"; }

# Seeds: valid inputs of each kind (mesh and cloud inputs start with a byte that picks the format).
s=$(seed log_reader)
./build/tools/glossy sim --duration 1 --record "$s/sim.log" >/dev/null
s=$(seed config); cp config/default.json tests/data/hostile/*.json "$s/"
s=$(seed world); cp config/worlds/tank.json "$s/"
s=$(seed survey)
printf '{"speed_mps": 0.3, "waypoints": [[1, 0, 1, 90], [0, 1, 1.5, 0], [-1, 0, 2, -90]]}\n' >"$s/a.json"
tetra_ply='ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n'
s=$(seed mesh)
{ printf '\001'; cat config/worlds/ladder.obj; } >"$s/ladder_obj"
{ printf '\000'; printf "$tetra_ply"; } >"$s/tetra_ply"
s=$(seed cloud)
{ printf '\001'; printf "$tetra_ply"; } >"$s/tetra_ply"
{ printf '\000'; printf '# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n0 0 0\n1 0 0\n0 1 0\n'; } >"$s/three_pcd"
if [ -f "$data/pointclouds/bun0.pcd" ]; then { printf '\000'; cat "$data/pointclouds/bun0.pcd"; } >"$s/bun0_pcd"; fi
s=$(seed g2o); cp tests/algorithms/slam/data/*.g2o "$s/"
if [ -f "$data/posegraphs/tinyGrid3D.g2o" ]; then cp "$data/posegraphs/tinyGrid3D.g2o" "$s/"; fi
s=$(seed vocabulary)
if [ -f "$data/pointclouds/bun0.pcd" ]; then
  ./build/tools/glossy vocab build "$data/pointclouds/bun0.pcd" "$data/pointclouds/bun4.pcd" \
    --words 5 --normal-radius 0.04 --shot-radius 0.04 --harris-radius 0.01 \
    --harris-threshold 0 -o "$s/bunny.vocab" >/dev/null 2>&1 || true
fi

s=$(seed checkpoint)
./build/firmware_app/glossyd --submaps 1 --quiet --set web.enabled=false --out "$work/mission" \
  >/dev/null 2>&1 && cp "$work/mission/checkpoint.bin" "$s/"

# The status server: requests as clients send them (each seed is one connection's bytes).
s=$(seed status_server)
for r in "GET /api/status" "GET /metrics" "GET /api/history" "GET /api/map" "GET /" "HEAD /app.js"; do
  printf '%s HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: */*\r\n\r\n' "$r" >"$s/$(echo "$r" | tr -c 'A-Za-z0-9' _)"
done
printf 'POST /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 4\r\n\r\nabcd' >"$s/post"
printf 'GET /api/status?x=1 HTTP/1.0\r\n\r\n' >"$s/http10_query"

for t in "${targets[@]}"; do
  time_s=$seconds
  if [ "$t" = log_reader ]; then time_s=$((seconds * 3)); fi
  echo "fuzz: $t for $time_s s"
  ./build-fuzz/tests/"$t"_fuzz -max_total_time="$time_s" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=2048 -print_final_stats=1 "$work/$t/corpus" "$work/$t/seed" 2>"$work/$t.log" ||
    { tail -50 "$work/$t.log"; echo "fuzz: $t FAILED (finding above)"; exit 1; }
  grep -E "stat::number_of_executed_units|stat::new_units_added|stat::peak_rss_mb" "$work/$t.log" |
    tr '\n' ' ' | sed "s/^/fuzz: $t: /"
  echo " corpus $(ls "$work/$t/corpus" | wc -l) files"
done
