#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A mission flown with a capacity set small on purpose (issue 16), checked from its outputs.

Usage: capacity_check.py DIR CAPACITY END [CLEAN_DIR]

CAPACITY is the name in metrics.json's `capacities` (factor_blocks, loop_closures,
keypoints_per_submap); END the `end` the mission must report (submaps: it degraded and went on;
capacity_exhausted: it ended cleanly). Checks:
- the mission ended as END, without a collision or a per-scan heap allocation, and wrote every
  output (metrics, events, timings, map, trajectories) with one submap event per submap (the
  last closed submap has none when the capacity ended the mission: it has no estimate);
- the capacity was reached and something was refused for it, and its use never exceeded it;
- when the mission went on, loop closures refused for it are events with reason "capacity"
  (factor_blocks, loop_closures), and metrics.json's accepted closures are the events' accepted ones;
- keypoints_per_submap: no submap event has more keypoints than the capacity;
- with CLEAN_DIR (the same mission without the limit): the missions agree up to the first
  submap where the capacity mattered (the same submap events before it).
"""
import json
import os
import sys


def main():
    d, name, end = sys.argv[1], sys.argv[2], sys.argv[3]
    clean = sys.argv[4] if len(sys.argv) > 4 else None
    problems = []
    for f in ("metrics.json", "events.jsonl", "timings.json", "map.ply",
              "trajectory_estimated.tum", "trajectory_deadreckoning.tum"):
        if not os.path.isfile(os.path.join(d, f)):
            problems.append(f"{f} was not written")
    if problems:
        print("capacity_check: FAIL " + "; ".join(problems))
        return 1
    m = json.load(open(os.path.join(d, "metrics.json")))
    ev = [json.loads(line) for line in open(os.path.join(d, "events.jsonl"))]
    subs = [e for e in ev if e["event"] == "submap"]
    loops = [e for e in ev if e["event"] == "loop_closure"]
    cap = m["capacities"][name]
    print(f"capacity_check: {d}: end {m['end']}, {m['submaps']} submaps, {name} {cap}")
    if m["end"] != end:
        problems.append(f"the mission ended {m['end']!r}, not {end!r}")
    if m["collisions"] != 0 or m["per_scan_heap_allocations"] != 0:
        problems.append(f"collisions {m['collisions']}, per-scan allocations "
                        f"{m['per_scan_heap_allocations']}")
    # Ended by the capacity, the last submap closed but has no estimate (no event).
    if len(subs) != m["submaps"] - (1 if end == "capacity_exhausted" else 0):
        problems.append(f"{len(subs)} submap events for {m['submaps']} submaps")
    if cap["refused"] == 0:
        problems.append(f"nothing was refused for {name}")
    if cap["high_water"] > cap["capacity"] or cap["used"] > cap["capacity"]:
        problems.append(f"{name} used beyond its capacity: {cap}")
    refused = [e for e in loops if e["reason"] == "capacity"]
    accepted = [e for e in loops if e["accepted"]]
    if name in ("factor_blocks", "loop_closures") and end == "submaps" and not refused:
        problems.append("no loop closure event was refused for capacity")
    if len(accepted) != m["loop_closures"]["accepted"]:
        problems.append(f"{len(accepted)} accepted closure events, metrics.json says "
                        f"{m['loop_closures']['accepted']}")
    if name == "keypoints_per_submap":
        over = [e["submap"] for e in subs if e["keypoints"] > cap["capacity"]]
        if over:
            problems.append(f"submaps with more keypoints than the capacity: {over}")
    if clean:
        ev_c = [json.loads(line) for line in open(os.path.join(clean, "events.jsonl"))]
        subs_c = [e for e in ev_c if e["event"] == "submap"]
        if name == "keypoints_per_submap":
            first = next((e["submap"] for e in subs_c if e["keypoints"] > cap["capacity"]), None)
        else:
            first = min((e["query"] for e in refused), default=None)
        if first is None:
            problems.append("the clean mission never needed more than the capacity")
        else:
            same = [a == b for a, b in zip(subs[:first], subs_c[:first])]
            if not all(same) or len(same) != first:
                problems.append(f"the missions differ before submap {first}, where the capacity "
                                f"first mattered")
            print(f"capacity_check: the same as {clean} up to submap {first}")
    if problems:
        print("capacity_check: FAIL " + "; ".join(problems))
        return 1
    print("capacity_check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
