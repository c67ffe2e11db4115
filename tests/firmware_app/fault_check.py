#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Sensor faults in whole missions (issue 16), checked from glossyd's outputs.

Usage: FAULT_KINDS=kind,... fault_check.py FAULTY_DIR CLEAN_DIR

Both missions fly the same world, seed and method; FAULTY's configuration injects faults
(hal.sim.faults, of the kinds FAULT_KINDS lists), CLEAN's injects none. Until the faults the two are the same
mission (lockstep, the same noise), so the first submap whose odometry spans a held interval
can be compared with CLEAN's submap of the same index. Checks:
- FAULTY completed its submaps, without a collision or a per-scan heap allocation;
- dead reckoning held its velocity and the odometry says so (dvl_hold_s > 0 in some submap);
- the odometry factor into that submap (graph.g2o's EDGE_XYH_ODOMETRY k-1 k) is less informative
  in x and y than CLEAN's at the same index (Ψ grew with the hold; the heading comes from the
  AHRS and keeps its information). Not U_r: a loop
  closure resets it, and once the earlier faults have changed the mission the two missions'
  closures differ;
- the counters of metrics.json's dead_reckoning and the HAL's refusals show each kind used
  (malformed: every stream refused samples for each reason hal::sim::Malform gives it).
"""
import json
import os
import sys


def load(d):
    m = json.load(open(os.path.join(d, "metrics.json")))
    t = json.load(open(os.path.join(d, "timings.json")))
    ev = [json.loads(line) for line in open(os.path.join(d, "events.jsonl"))]
    return m, t, [e for e in ev if e["event"] == "submap"]


def odometry_information(d, k):
    """The diagonal (x, y, heading) of the information of graph.g2o's odometry factor k-1 -> k."""
    for line in open(os.path.join(d, "graph.g2o")):
        f = line.split()
        if f and f[0] == "EDGE_XYH_ODOMETRY" and int(f[1]) == k - 1 and int(f[2]) == k:
            upper = [float(x) for x in f[6:12]]  # xx xy xh yy yh hh
            return upper[0], upper[3], upper[5]
    return None


def main():
    faulty_dir, clean_dir = sys.argv[1], sys.argv[2]
    kinds = set(filter(None, os.environ.get("FAULT_KINDS", "").split(",")))
    m, t, subs = load(faulty_dir)
    mc, _, subs_clean = load(clean_dir)
    problems = []
    if m["end"] not in ("submaps", "exploration_complete"):
        problems.append(f"the mission ended {m['end']!r}")
    if m["collisions"] != 0 or m["per_scan_heap_allocations"] != 0:
        problems.append(f"collisions {m['collisions']}, per-scan allocations "
                        f"{m['per_scan_heap_allocations']}")
    dr = m["dead_reckoning"]
    held = [e for e in subs if e["dvl_hold_s"] > 0.5]
    print(f"fault_check: {faulty_dir}: {m['submaps']} submaps, end {m['end']}, dead reckoning {dr}")
    print("fault_check: per submap hold s / frozen s / U_r (clean U_r): " + "; ".join(
        f"{e['submap']}: {e['dvl_hold_s']:.1f} / {e['depth_frozen_s']:.1f} / {e['u_r']:.3f} "
        f"({subs_clean[e['submap']]['u_r']:.3f})" if e["submap"] < len(subs_clean) else
        f"{e['submap']}: {e['dvl_hold_s']:.1f} / {e['depth_frozen_s']:.1f} / {e['u_r']:.3f}"
        for e in subs))
    if kinds & {"dvl_dropout", "dvl_lost_lock", "time_jump"}:
        if not held:
            problems.append("no submap's odometry has held time although the DVL failed")
        else:
            first = held[0]
            k = first["submap"]
            if k >= len(subs_clean):
                problems.append(f"the clean mission has no submap {k}")
            else:
                held_info = odometry_information(faulty_dir, k)
                clean_info = odometry_information(clean_dir, k)
                print(f"fault_check: odometry information into submap {k} (x, y, heading): "
                      f"{held_info} with {first['dvl_hold_s']} s held, clean {clean_info}")
                if held_info is None or clean_info is None:
                    problems.append(f"no odometry factor {k - 1} -> {k} in graph.g2o")
                elif not (held_info[0] < clean_info[0] and held_info[1] < clean_info[1]):
                    problems.append(f"submap {k}: odometry information {held_info} with "
                                    f"{first['dvl_hold_s']} s held, not below the clean "
                                    f"mission's {clean_info} in x and y")
    if "dvl_lost_lock" in kinds and dr["dvl_without_lock"] == 0:
        problems.append("no DVL sample without lock was counted")
    if "ahrs_spike" in kinds and dr["attitude_spikes"] == 0:
        problems.append("no AHRS spike was counted")
    if "depth_frozen" in kinds:
        if dr["frozen_depth_readings"] == 0 or not any(e["depth_frozen_s"] > 0.5 for e in subs):
            problems.append("the frozen depth sensor was not counted in any submap")
    if "sonar_blackout" in kinds and dr["scans_without_return"] == 0:
        problems.append("no scan without a return was counted")
    streams = t["runtime"]["streams"]
    rejected = sum(s["rejected"] for s in streams.values())
    if kinds & {"out_of_order", "duplicate"} and rejected == 0:
        problems.append("no out-of-order or duplicated sample was refused")
    if "malformed" in kinds:
        expected = {"dvl": ["non_finite", "out_of_range"],
                    "attitude": ["non_finite", "out_of_range"],
                    "depth": ["non_finite", "out_of_range"],
                    "sonar": ["bad_beam_count", "out_of_range", "non_finite"],
                    "status": ["out_of_range"]}
        for name, reasons in expected.items():
            got = streams[name]["reasons"]
            missing = [r for r in reasons if got.get(r, 0) == 0]
            if missing:
                problems.append(f"stream {name} refused none for {missing}: {got}")
    print(f"fault_check: samples refused at the HAL boundary: {rejected}")
    if problems:
        print("fault_check: FAIL " + "; ".join(problems))
        return 1
    print("fault_check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
