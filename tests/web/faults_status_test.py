#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""The status shows sensor faults while they happen (issue 16).

    faults_status_test.py GLOSSYD [--out DIR]

Starts GLOSSYD on a paced simulated mission (4 submaps at 5x) whose simulator injects, from
12 s to 30 s of mission time, a DVL dropout, a sonar blackout and a frozen depth sensor
(hal.sim.faults), and polls /api/status every 0.1 s. Passes when, in the status's `faults`:
- before the window (mission time < 11 s) no fault is active;
- inside it (from 15 s, when 2 s of frozen readings have passed, to 29 s: 2.8 s of wall
  clock) dvl_hold, sonar_blind and depth_frozen are each seen active in at least two polls,
  their seconds growing (sonar_blind: its count);
- after it (from 32 s) dvl_hold, sonar_blind and depth_frozen are inactive again, their counts
  kept;
and glossyd ends with exit code 0 on SIGTERM. Standard library only; bounded (60 s), 127.0.0.1.
"""

import argparse
import os
import signal
import sys
import tempfile
import time

from glossyd_child import GlossydChild
from load_test import Failed, get_status

WINDOW = (12.0, 30.0)
WATCHED = ("dvl_hold", "sonar_blind", "depth_frozen")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("glossyd")
    ap.add_argument("--out")
    args = ap.parse_args()

    def on_alarm(signum, frame):
        raise Failed("overall timeout: the test ran over 60 s")

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(60)
    out = os.path.abspath(args.out or tempfile.mkdtemp(prefix="glossy_faults_"))
    os.makedirs(out, exist_ok=True)
    faults = ",".join(f"{k}:{WINDOW[0]:g}:{WINDOW[1] - WINDOW[0]:g}"
                      for k in ("dvl_dropout", "sonar_blackout", "depth_frozen"))
    argv = [os.path.abspath(args.glossyd), "--hal", "sim", "--submaps", "4", "--time-scale", "5",
            "--quiet", "--linger", "3", "--set", "web.port=0",
            "--set", f'hal.sim.faults="{faults}"', "--out", os.path.join(out, "mission")]
    print("faults_status_test: " + " ".join(argv), flush=True)
    child = GlossydChild(argv)
    problems = []
    seen = {"before": {}, "inside": {}, "after": {}}
    try:
        port = child.wait_port(20, Failed)
        while True:
            s = get_status(port)
            t = s["mission"]["elapsed_s"] or 0.0
            phase = ("before" if t < WINDOW[0] - 1 else
                     "inside" if WINDOW[0] + 3 <= t < WINDOW[1] - 1 else
                     "after" if t >= WINDOW[1] + 2 else None)
            if phase is not None:
                for f in s["faults"]:
                    seen[phase].setdefault(f["name"], []).append(f)
            if s["mission"]["mode"] == "done":
                break
            time.sleep(0.1)
        rc = child.terminate(15)
        if rc is None:
            raise Failed("glossyd still running 15 s after SIGTERM")
        if rc != 0:
            problems.append(f"glossyd exited {rc} on SIGTERM")
        for phase, by_name in seen.items():
            if not by_name:
                problems.append(f"no status polled {phase} the window")
        for name, polls in seen["before"].items():
            if any(f["active"] for f in polls):
                problems.append(f"{name} active before the faults")
        for name in WATCHED:
            inside = seen["inside"].get(name, [])
            active = [f for f in inside if f["active"]]
            if not active:
                problems.append(f"{name} never active inside the window ({len(inside)} polls)")
            elif not (active[-1]["count"] > active[0]["count"] if name == "sonar_blind" else
                      active[-1]["seconds"] > active[0]["seconds"]):
                problems.append(f"{name}: its count or seconds did not grow: {active[0]} .. "
                                f"{active[-1]}")
            after = seen["after"].get(name, [])
            if any(f["active"] for f in after):
                problems.append(f"{name} still active after the window")
            if after and active and after[-1]["count"] < active[-1]["count"]:
                problems.append(f"{name}: its count went back after the window")
            print(f"faults_status_test: {name}: {len(active)} of {len(inside)} polls active "
                  f"inside; last {active[-1] if active else None}; after "
                  f"{after[-1] if after else None}")
    except Failed as e:
        problems.append(str(e))
    finally:
        signal.alarm(0)
        child.kill()
    if problems:
        for p in problems:
            print(f"faults_status_test: FAIL {p}", file=sys.stderr)
        print(child.tail(), file=sys.stderr)
        return 1
    print("faults_status_test: PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
