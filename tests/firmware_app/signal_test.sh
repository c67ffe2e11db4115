#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# SIGINT and SIGTERM in the middle of a mission (issue 13): glossyd finishes the stage it is in,
# writes every output and exits 0 with `end` "signal". Once in lockstep (the front end waits for
# each back end) and once paced at 50x (the front end does not wait; the back end, on its own
# thread, finishes the submap it works on, and the outputs hold only submaps with an estimate).
# Usage: signal_test.sh GLOSSYD OUT_DIR
set -uo pipefail
glossyd=$1 out=$2
rm -rf "$out"
mkdir -p "$out"
fail() { echo "signal_test: FAIL $*"; exit 1; }

# Runs glossyd with "$@" and sends signal SIG once its stderr shows submap 2.
signal_after_second() {
  local sig=$1 dir=$2
  shift 2
  "$glossyd" "$@" --submaps 25 --set web.enabled=false --out "$dir" >"$dir.out" 2>"$dir.err" &
  local pid=$!
  for _ in $(seq 6000); do
    grep -q "submap 2/" "$dir.err" 2>/dev/null && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.01
  done
  kill "-$sig" "$pid" 2>/dev/null
  local status=0
  for _ in $(seq 3000); do kill -0 "$pid" 2>/dev/null || break; sleep 0.01; done
  kill -0 "$pid" 2>/dev/null && { kill -KILL "$pid"; fail "$dir: still running 30 s after SIG$sig"; }
  wait "$pid"
  status=$?
  [ "$status" = 0 ] || fail "$dir: exit $status after SIG$sig ($(tail -2 "$dir.err"))"
  for f in events.jsonl graph.g2o metrics.json timings.json map.bt map.ply map_truth.ply \
    trajectory_estimated.tum trajectory_deadreckoning.tum trajectory_truth.tum checkpoint.bin; do
    [ -s "$dir/$f" ] || fail "$dir: $f missing or empty after SIG$sig"
  done
  python3 - "$dir" "$sig" <<'PY' || exit 1
import json, sys
d, sig = sys.argv[1], sys.argv[2]
m = json.load(open(f"{d}/metrics.json"))
t = json.load(open(f"{d}/timings.json"))["runtime"]
events = [json.loads(l) for l in open(f"{d}/events.jsonl")]
submaps = [e for e in events if e["event"] == "submap"]
vertices = sum(1 for l in open(f"{d}/graph.g2o") if l.startswith("VERTEX_SE3:QUAT"))
problems = []
if m["end"] != "signal":
    problems.append(f"end {m['end']!r}, not 'signal'")
if not 2 <= m["submaps"] < 25:
    problems.append(f"{m['submaps']} submaps closed (the signal came after the second)")
if len(submaps) < 2 or vertices != len(submaps):
    problems.append(f"{len(submaps)} submap events but {vertices} graph vertices")
print(f"signal_test: {d}: SIG{sig} -> end {m['end']}, {m['submaps']} closed, "
      f"{len(submaps)} processed, pace {t['pace']}, overruns {t['deadline_overruns']}")
if problems:
    print("signal_test: FAIL " + "; ".join(problems))
    sys.exit(1)
PY
}

signal_after_second INT "$out/lockstep" --hal sim --seed 1
signal_after_second TERM "$out/paced" --hal sim --seed 1 --time-scale 50
echo "signal_test: ok"
