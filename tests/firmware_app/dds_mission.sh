#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The two-process mission over Cyclone DDS (issue 13), run inside a loopback-only network
# namespace by scripts/netns_run.sh: `glossy sim --dds` is the vehicle, glossyd flies SUBMAPS
# submaps with it in the loop. Checks that the mission completes its submaps, that the vehicle
# followed glossyd's trajectories, and that at the vehicle's pace nothing was dropped and every
# back end met its deadline. MODE restart: the vehicle is killed once glossyd has closed its
# first submap and a new one started 2 s later: the mission must go on and count the restart.
# MODE burst: glossyd's sonar queue holds 4 scans while the vehicle sends TIME_SCALE times the
# sonar's rate: nothing blocks, the mission completes its submaps, and every scan is accounted
# for (delivered or rejected; what the queue drops is counted). Since the back end has its own
# thread the front end keeps up with 10x and the queue does not overflow (before, each back end
# overflowed it); its high water and drops are printed. MODE malformed: from 3 s to 13 s of
# simulated time the vehicle spoils every 5th sample of each stream after its own HAL boundary
# (NaN and absurd values, wrong beam counts: hal.sim.faults' `malformed`): the mission completes,
# and glossyd refuses exactly the spoiled samples, each for the reason the vehicle reports.
# Usage: dds_mission.sh GLOSSY GLOSSYD OUT_DIR SUBMAPS TIME_SCALE [plain|restart|burst|malformed]
set -euo pipefail
glossy=$1 glossyd=$2 out=$3 submaps=$4 scale=$5 mode=${6:-plain}
restart=0
[ "$mode" = restart ] && restart=1
extra=()
[ "$mode" = burst ] && extra=(--set queues.sonar_depth=4)
vehicle_extra=()
[ "$mode" = malformed ] && vehicle_extra=(--set 'hal.sim.faults="malformed:3:10"')
rm -rf "$out"
mkdir -p "$out"
vehicle=
cleanup() { if [ -n "$vehicle" ]; then kill "$vehicle" 2>/dev/null || true; fi; }
trap cleanup EXIT

start_vehicle() {
  "$glossy" sim --dds --time-scale "$scale" --wait-subscriber 30 --duration 3600 --seed 3 \
    "${vehicle_extra[@]}" >"$out/vehicle$1.json" 2>"$out/vehicle$1.log" &
  vehicle=$!
}

start_vehicle 1
"$glossyd" --hal dds --time-scale "$scale" --submaps "$submaps" --set web.enabled=false \
  --set mission.silence_timeout_s=60 "${extra[@]}" --out "$out/mission" \
  >"$out/summary.json" 2>"$out/glossyd.log" &
glossyd_pid=$!
if [ "$restart" = 1 ]; then
  # Once the first submap is closed (glossyd's progress line), restart the vehicle.
  for _ in $(seq 600); do
    if grep -q "submap 1/" "$out/glossyd.log"; then break; fi
    if ! kill -0 "$glossyd_pid" 2>/dev/null; then break; fi
    sleep 0.1
  done
  kill -TERM "$vehicle"
  wait "$vehicle" || true
  sleep 2
  start_vehicle 2
fi
status=0
wait "$glossyd_pid" || status=$?
kill -TERM "$vehicle" 2>/dev/null || true
wait "$vehicle" || true
vehicle=
if [ "$status" != 0 ]; then
  echo "glossyd exited with $status"; cat "$out/glossyd.log"; exit 1
fi
exec /usr/bin/python3 - "$out" "$submaps" "$mode" <<'EOF'
import json, sys
out, submaps, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
restart = mode == "restart"
summary = json.loads(open(f"{out}/summary.json").read())
timings = json.load(open(f"{out}/mission/timings.json"))
vehicles = [json.loads(open(f"{out}/vehicle{k}.json").read()) for k in ([1, 2] if restart else [1])]
rt = timings["runtime"]
problems = []
if summary["hal"] != "dds" or summary["submaps"] != submaps or summary["end"] != "submaps":
    problems.append(f"the mission did not complete its {submaps} submaps: {summary}")
received = sum(v["commands_received"] for v in vehicles)
rejected = sum(v["commands_rejected"] for v in vehicles)
if received < 2 or rejected != 0:
    problems.append(f"the vehicle received {received} commands ({rejected} rejected)")
streams = rt["streams"]
if mode == "burst":
    sonar_q = rt["queues"]["queue.sonar"]
    if sonar_q["high_water"] > sonar_q["capacity"] or (
            sonar_q["overflows"] > 0 and sonar_q["high_water"] != sonar_q["capacity"]):
        problems.append(f"queue.sonar's figures do not add up: {sonar_q}")
    s = streams["sonar"]
    if s["delivered"] + s["rejected"] != s["received"]:
        problems.append(f"sonar samples unaccounted for: {s}")
else:
    for name, q in rt["queues"].items():
        if q["overflows"] != 0:
            problems.append(f"{name} dropped {q['overflows']}")
if mode == "malformed":
    spoiled = vehicles[0]["malformed"]
    for name, s in streams.items():
        want = spoiled[name]
        if s["missed"] != 0:
            problems.append(f"stream {name} missed {s['missed']}: the counts cannot be compared")
        elif s["reasons"] != want:
            problems.append(f"stream {name}: refused {s['reasons']}, the vehicle spoiled {want}")
        elif sum(want.values()) == 0:
            problems.append(f"stream {name}: the vehicle spoiled nothing")
if mode in ("burst", "malformed"):
    pass
elif restart:
    if streams["sonar"]["restarts"] < 1:
        problems.append(f"the vehicle's restart was not counted: {streams['sonar']}")
else:
    if rt["deadline_overruns"] != 0:
        problems.append(f"{rt['deadline_overruns']} back ends missed the {rt['deadline_s']} s deadline")
    for name, s in streams.items():
        if s["missed"] != 0 or s["rejected"] != 0:
            problems.append(f"stream {name}: {s}")
print(json.dumps({"submaps": summary["submaps"], "commands_received": received,
                  "deadline_s": rt["deadline_s"], "back_end_max_s": rt["back_end_max_s"],
                  "back_end_p99_s": rt["back_end_p99_s"], "queues": rt["queues"],
                  "sonar": streams["sonar"], "latency_ms": rt.get("sample_to_front_end_ms")}))
if problems:
    print("\n".join(problems))
    print(open(f"{out}/glossyd.log").read())
    sys.exit(1)
EOF
