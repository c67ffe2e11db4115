#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A long mission (issue 16), checked from its outputs: memory within the plan and back-end time
that grows no faster than linearly with the submaps.

Usage: long_mission_check.py DIR SUBMAPS

Checks, from DIR/metrics.json and DIR/timings.json (`memory`, sampled after every back end):
- the mission flew SUBMAPS submaps without a heap allocation on the per-scan path (collisions,
  loop closures, the map's error and U_r are printed, not judged: they are the estimate's and
  the planner's, which the mission checks of the tank judge);
- its resident memory never exceeded what the process had before the plan plus the plan's
  budget (arenas and heap bounds) plus SLACK_MIB for what no plan line covers (thread stacks,
  the C library's per-thread arenas);
- resident memory after the first tenth of the mission grew by less than the plan's heap
  bounds plus SLACK_MIB (the arenas are touched at start, so later growth is the libraries'
  heap, which the bounds budget). Both bounds are the plan's, and loose: the OctoMap's bound is
  its worst case, a fully known volume;
- back-end time per submap: the median over the last quarter of the submaps is at most
  MAX_RATIO times the median over the second quarter. Linear growth from 0 gives 7/3 (2.3),
  quadratic 49/9 (5.4).
Prints the curve in tenths (submap, median back-end s, resident MiB) for docs/reliability.md.
"""
import json
import os
import statistics
import sys

SLACK_MIB = 48.0
MAX_RATIO = 3.0


def main():
    d, submaps = sys.argv[1], int(sys.argv[2])
    m = json.load(open(os.path.join(d, "metrics.json")))
    t = json.load(open(os.path.join(d, "timings.json")))
    mem = t["memory"]
    rss, be = mem["rss_mib_per_submap"], mem["back_end_s_per_submap"]
    problems = []
    if m["submaps"] != submaps or m["end"] != "submaps":
        problems.append(f"{m['submaps']} submaps, end {m['end']!r} (wanted {submaps})")
    if m["per_scan_heap_allocations"] != 0:
        problems.append(f"{m['per_scan_heap_allocations']} heap allocations on the per-scan path")
    # Reported, not judged here: what the long mission says of the estimate and the planner
    # (docs/reliability.md, "Long missions").
    print(f"long_mission_check: {m['submaps']} submaps, end {m['end']}, collisions "
          f"{m['collisions']}, loop closures {m['loop_closures']['accepted']} accepted "
          f"({m['loop_closures']['wrong']} wrong), cloud-to-cloud mean "
          f"{m['cloud_to_cloud']['mean_m']:.3f} m, final U_r {m['u_r']['final']:.2f}")
    bound = mem["rss_before_plan_mib"] + mem["plan_budgeted_mib"] + SLACK_MIB
    if mem["rss_max_mib"] > bound:
        problems.append(f"resident memory reached {mem['rss_max_mib']:.1f} MiB, over "
                        f"{bound:.1f} MiB (before the plan {mem['rss_before_plan_mib']:.1f} + "
                        f"plan {mem['plan_budgeted_mib']:.1f} + {SLACK_MIB})")
    n = len(be)
    if n >= 10 and len(rss) == n:
        grown = mem["rss_max_mib"] - rss[n // 10]
        allowed = mem["plan_heap_bounds_mib"] + SLACK_MIB
        print(f"long_mission_check: resident memory grew {grown:.1f} MiB after submap {n // 10} "
              f"(heap bounds {mem['plan_heap_bounds_mib']:.1f} MiB + {SLACK_MIB})")
        if grown > allowed:
            problems.append(f"resident memory grew {grown:.1f} MiB after the first tenth, over "
                            f"the plan's heap bounds {mem['plan_heap_bounds_mib']:.1f} MiB + "
                            f"{SLACK_MIB}")
    if n < 8 or len(rss) != n:
        problems.append(f"{n} back-end times, {len(rss)} memory samples")
    else:
        q2 = statistics.median(be[n // 4:n // 2])
        q4 = statistics.median(be[3 * n // 4:])
        ratio = q4 / q2 if q2 > 0 else float("inf")
        print(f"long_mission_check: back end median {q2:.3f} s (second quarter), {q4:.3f} s "
              f"(last quarter): ratio {ratio:.2f} (linear 2.3, quadratic 5.4)")
        if ratio > MAX_RATIO:
            problems.append(f"back-end time grew {ratio:.2f}x from the second quarter to the "
                            f"last (> {MAX_RATIO})")
        print("long_mission_check: submap, median back end s, resident MiB:")
        step = max(1, n // 10)
        for k in range(0, n, step):
            part = be[k:k + step]
            print(f"  {k + 1:4d}-{min(n, k + step):4d}  {statistics.median(part):.3f}  "
                  f"{max(rss[k:k + step]):.1f}")
    print(f"long_mission_check: resident max {mem['rss_max_mib']:.1f} MiB (bound {bound:.1f}); "
          f"plan {mem['plan_budgeted_mib']:.1f} MiB, before it {mem['rss_before_plan_mib']:.1f}")
    if problems:
        print("long_mission_check: FAIL " + "; ".join(problems))
        return 1
    print("long_mission_check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
