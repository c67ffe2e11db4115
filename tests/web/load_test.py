#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Load test of glossyd's status server.

    load_test.py GLOSSYD [--clients 200] [--duration 30] [--out DIR]
                 [--time-scale 4] [--submaps N] [--min-ok 0.95]

The criterion: "200 concurrent clients polling /api/status for 30 s on 127.0.0.1 (a bounded
loop that stops by itself): the mission's per-submap deadline is still met and no sensor sample
is dropped; the test prints the request rate and latency percentiles".

Starts GLOSSYD on a paced simulated mission (--time-scale 4: a 10 s submap every 2.5 s of wall
clock) long enough to outlast the load (by default duration + 10 s of submaps), waits until the
mission runs, then runs CLIENTS concurrent clients (asyncio, raw sockets, one HTTP/1.1
`GET /api/status` with `Connection: close` per connection, 2 s timeout per request) for exactly
DURATION seconds. Right after the load it reads /api/status, ends glossyd with SIGTERM (exit code
0 expected) and prints the request count, rate, latency percentiles, errors by kind and the
mission's figures; it writes them as JSON to DIR/load.json.

Passes when at least MIN_OK of the requests got 200, the mission was running for the whole
load, deadline_overruns == 0 and back_end_max_s < deadline_s, every sensor's missed == 0 and
every queue's dropped == 0 (and at least one submap closed during the load, so that the
deadline check is not vacuous). The client shares the machine's cores with glossyd on purpose;
the CPU seconds of glossyd's threads, of the client and of other processes during the load are
printed and saved, to tell a loaded machine from a slow server. --clients 0 flies the same
mission without load (a baseline). Exit status 0 on pass, 1 on failure, 2 for a usage error.
Standard library only (Linux /proc for the CPU figures).
"""

import argparse
import asyncio
import collections
import http.client
import json
import math
import os
import re
import shutil
import signal
import sys
import tempfile
import time

from glossyd_child import GlossydChild

HOST = "127.0.0.1"
PORT_TIMEOUT_S = 20
RUNNING_TIMEOUT_S = 20
REQUEST_TIMEOUT_S = 2.0
SUBMAP_MISSION_S = 10.0  # 100 sonar scans at 10 Hz
MARGIN_S = 10.0


class Failed(Exception):
    pass


class OverallTimeout(Exception):
    pass


def thread_cpu(pid):
    """CPU seconds (user + system) of each thread of `pid` by thread name, from /proc (Linux);
    {} when unavailable."""
    out = collections.Counter()
    tick = os.sysconf("SC_CLK_TCK")
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return {}
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat", encoding="ascii", errors="replace") as f:
                stat = f.read()
        except OSError:
            continue
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2:].split()
        out[name] += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return out


def machine_busy_s():
    """CPU seconds since boot (all cores, /proc/stat) the machine spent in processes (user,
    nice, system) and in interrupts (irq, softirq: loopback traffic is mostly softirq), or
    None."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            v = [int(x) for x in f.readline().split()[1:8]]
    except (OSError, ValueError):
        return None
    tick = os.sysconf("SC_CLK_TCK")
    return {"processes": (v[0] + v[1] + v[2]) / tick, "interrupts": (v[5] + v[6]) / tick}


def cpu_delta(before, after):
    return {k: round(after.get(k, 0) - before.get(k, 0), 2)
            for k in sorted(set(before) | set(after), key=lambda k: -(after.get(k, 0) -
                                                                      before.get(k, 0)))}


def mission_health_failures(status):
    """What is wrong with a mission under load, from its /api/status: a deadline overrun or a
    back end not below its deadline, a sensor sample missed, a queue that dropped."""
    m = status["mission"]
    fails = []
    dl, bem = m["deadline_s"], m["back_end_max_s"]
    if m["deadline_overruns"] != 0:
        fails.append(f"deadline_overruns = {m['deadline_overruns']} (deadline {dl} s)")
    if dl is None or bem is None or not bem < dl:
        fails.append(f"back_end_max_s {bem} is not below deadline_s {dl}")
    for s in status["sensors"]:
        if s["missed"] != 0:
            fails.append(f"sensor {s['name']} missed {s['missed']} sample(s)")
    for q in status["queues"]:
        if q["dropped"] != 0:
            fails.append(f"queue {q['name']} dropped {q['dropped']} item(s)")
    return fails


def get_status(port, timeout=5.0, attempts=3):
    last = None
    for _ in range(attempts):
        conn = http.client.HTTPConnection(HOST, port, timeout=timeout)
        try:
            conn.request("GET", "/api/status", headers={"Connection": "close"})
            r = conn.getresponse()
            body = r.read()
            if r.status == 200:
                return json.loads(body)
            last = f"status {r.status}"
        except (OSError, http.client.HTTPException, ValueError) as e:
            last = f"{type(e).__name__}: {e}"
        finally:
            conn.close()
        time.sleep(0.2)
    raise Failed(f"GET /api/status failed {attempts} times: {last}")


# ---------------------------------------------------------------------------------------------
# the load


class Tally:
    def __init__(self):
        self.started = 0
        self.latencies_ok = []   # seconds, 200 responses
        self.latencies_all = []  # seconds, every complete response
        self.statuses = collections.Counter()
        self.errors = collections.Counter()  # by kind, including non-200 statuses


def parse_response(data):
    """Returns (status, problem): problem is None for a complete response."""
    if not data:
        return None, "empty_response"
    end = data.find(b"\r\n")
    if end < 0:
        return None, "no_status_line"
    m = re.match(rb"^HTTP/1\.[01] (\d{3})", data[:end])
    if not m:
        return None, "bad_status_line"
    status = int(m.group(1))
    head_end = data.find(b"\r\n\r\n")
    if head_end < 0:
        return status, "incomplete_headers"
    m = re.search(rb"\r\ncontent-length:\s*(\d+)", data[:head_end + 2], re.IGNORECASE)
    if m and len(data) - head_end - 4 < int(m.group(1)):
        return status, "short_body"
    return status, None


async def one_request(port, request):
    reader, writer = await asyncio.open_connection(HOST, port)
    try:
        writer.write(request)
        await writer.drain()
        return await reader.read()  # until the server closes (Connection: close)
    finally:
        writer.close()


async def client(port, request, end, tally):
    loop = asyncio.get_running_loop()
    while loop.time() < end:
        tally.started += 1
        t0 = loop.time()
        try:
            data = await asyncio.wait_for(one_request(port, request), REQUEST_TIMEOUT_S)
        except asyncio.TimeoutError:
            tally.errors["timeout"] += 1
            continue
        except ConnectionRefusedError:
            tally.errors["connection_refused"] += 1
            await asyncio.sleep(0.05)
            continue
        except ConnectionResetError:
            tally.errors["connection_reset"] += 1
            continue
        except OSError as e:
            tally.errors[f"os_error_{e.errno}"] += 1
            await asyncio.sleep(0.01)
            continue
        except Exception as e:  # anything else, by its class
            tally.errors[type(e).__name__] += 1
            continue
        dt = loop.time() - t0
        status, problem = parse_response(data)
        if problem:
            tally.errors[problem] += 1
            continue
        tally.statuses[status] += 1
        tally.latencies_all.append(dt)
        if status == 200:
            tally.latencies_ok.append(dt)
        else:
            tally.errors[f"http_{status}"] += 1


async def run_load(port, clients, duration):
    request = (f"GET /api/status HTTP/1.1\r\nHost: {HOST}:{port}\r\n"
               f"Accept: application/json\r\nConnection: close\r\n\r\n").encode("ascii")
    tally = Tally()
    loop = asyncio.get_running_loop()
    t0 = loop.time()
    end = t0 + duration
    tasks = [asyncio.create_task(client(port, request, end, tally)) for _ in range(clients)]
    if not tasks:  # baseline: the mission alone for the same time
        await asyncio.sleep(duration)
    # Every client stops by itself at `end` (at most one request timeout later); the bound below
    # only guards against a bug in this file.
    done, pending = ((await asyncio.wait(tasks, timeout=duration + REQUEST_TIMEOUT_S + 5))
                     if tasks else (set(), set()))
    for t in pending:
        t.cancel()
    if pending:
        await asyncio.gather(*pending, return_exceptions=True)
    for t in done:
        if t.exception() is not None:
            raise Failed(f"a client task failed: {t.exception()!r}")
    wall = loop.time() - t0
    return tally, wall, len(pending)


def percentile(sorted_values, p):
    """Nearest-rank percentile of a sorted list (None when empty)."""
    if not sorted_values:
        return None
    k = max(0, min(len(sorted_values) - 1, math.ceil(p / 100.0 * len(sorted_values)) - 1))
    return sorted_values[k]


def ms(x):
    return None if x is None else round(1000.0 * x, 3)


# ---------------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("glossyd", help="path of the glossyd executable")
    ap.add_argument("--clients", type=int, default=200,
                    help="concurrent clients (0: no load, a baseline of the mission alone)")
    ap.add_argument("--duration", type=float, default=30.0, help="seconds of load")
    ap.add_argument("--out", help="directory for load.json and glossyd's outputs (DIR/mission); "
                    "default: a temporary one")
    ap.add_argument("--time-scale", type=float, default=4.0,
                    help="glossyd --time-scale (default 4: a submap every 2.5 s)")
    ap.add_argument("--submaps", type=int,
                    help="glossyd --submaps (default: enough for duration + 10 s)")
    ap.add_argument("--min-ok", type=float, default=0.95,
                    help="fraction of requests that must get 200 (default 0.95)")
    args = ap.parse_args()
    if args.clients < 0 or args.duration <= 0 or args.time_scale <= 0:
        ap.error("--duration and --time-scale must be positive, --clients at least 0")
    submap_wall_s = SUBMAP_MISSION_S / args.time_scale
    submaps = args.submaps or int(math.ceil((args.duration + MARGIN_S) / submap_wall_s))

    def on_alarm(signum, frame):
        raise OverallTimeout()

    overall_s = int(args.duration + 60)  # 90 s with the default 30 s of load
    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(overall_s)

    temp = None
    out = args.out
    if out is None:
        out = temp = tempfile.mkdtemp(prefix="glossy_load_")
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    mission_out = os.path.join(out, "mission")
    child = None
    ok = False
    report = {"clients": args.clients, "duration_s": args.duration, "time_scale": args.time_scale,
              "submaps_target": submaps, "pass": False, "failures": []}
    try:
        argv = [os.path.abspath(args.glossyd), "--hal", "sim", "--out", mission_out,
                "--submaps", str(submaps),
                "--time-scale", f"{args.time_scale:g}", "--linger", "10", "--quiet",
                "--set", "web.port=0"]
        print("load_test: " + " ".join(argv), flush=True)
        child = GlossydChild(argv)
        port = child.wait_port(PORT_TIMEOUT_S, lambda m: Failed("port line: " + m))
        # The load must overlap the running mission: wait until it left "starting".
        t_wait = time.monotonic()
        while True:
            before = get_status(port)
            if before["mission"]["mode"] not in ("starting",):
                break
            if time.monotonic() - t_wait > RUNNING_TIMEOUT_S:
                raise Failed(f"the mission did not start within {RUNNING_TIMEOUT_S} s "
                             f"(mode {before['mission']['mode']})")
            time.sleep(0.1)
        if before["mission"]["mode"] == "done":
            raise Failed("the mission was done before the load started")
        print(f"load_test: glossyd (pid {child.proc.pid}) on {HOST}:{port}, mission running "
              f"(mode {before['mission']['mode']}, submap {before['mission']['submaps']}/"
              f"{before['mission']['target_submaps']}); {args.clients} clients for "
              f"{args.duration:g} s", flush=True)
        wall_before = time.monotonic()
        cpu_before, self_before = thread_cpu(child.proc.pid), os.times()
        busy_before = machine_busy_s()
        # The clients stand for operators on other machines; here they share glossyd's two
        # cores, so they run at a lower priority (glossyd, started before, keeps its own), as
        # the status server's workers do inside glossyd (docs/status-api.md).
        os.nice(10)
        tally, wall, pending = asyncio.run(run_load(port, args.clients, args.duration))
        busy_after = machine_busy_s()
        cpu_after, self_after = thread_cpu(child.proc.pid), os.times()
        if child.proc.poll() is not None:
            raise Failed(f"glossyd exited during the load with {child.proc.returncode} "
                         f"(requests {tally.started}, errors {dict(tally.errors)})")
        after = get_status(port)
        wall_after = time.monotonic()
        rc = child.terminate(15)
        if rc is None:
            raise Failed("glossyd still running 15 s after SIGTERM")

        # Figures.
        lat = sorted(tally.latencies_ok)
        lat_all = sorted(tally.latencies_all)
        answered = sum(tally.statuses.values())
        ok200 = tally.statuses.get(200, 0)
        total = tally.started
        m0, m = before["mission"], after["mission"]
        report.update({
            "requests": total,
            "responses": answered,
            "ok_200": ok200,
            "ok_fraction": (ok200 / total) if total else 0.0,
            "load_wall_s": round(wall, 3),
            "rate_rps": round(total / wall, 1) if wall > 0 else 0.0,
            "ok_rate_rps": round(ok200 / wall, 1) if wall > 0 else 0.0,
            "latency_ms": {"p50": ms(percentile(lat, 50)), "p90": ms(percentile(lat, 90)),
                           "p99": ms(percentile(lat, 99)), "max": ms(lat[-1] if lat else None),
                           "mean": ms(sum(lat) / len(lat)) if lat else None},
            "latency_all_responses_ms": {"p50": ms(percentile(lat_all, 50)),
                                         "p99": ms(percentile(lat_all, 99)),
                                         "max": ms(lat_all[-1] if lat_all else None)},
            "statuses": {str(k): v for k, v in sorted(tally.statuses.items())},
            "errors": dict(sorted(tally.errors.items())),
            "clients_cancelled": pending,
            "glossyd_exit_code": rc,
            "mission": {
                "mode_before": m0["mode"], "mode_after": m["mode"],
                "submaps_before": m0["submaps"], "submaps_after": m["submaps"],
                "target_submaps": m["target_submaps"],
                "elapsed_s_before": m0["elapsed_s"], "elapsed_s_after": m["elapsed_s"],
                "pace": (round((m["elapsed_s"] - m0["elapsed_s"]) /
                               (wall_after - wall_before), 3)
                         if m["elapsed_s"] is not None and m0["elapsed_s"] is not None else None),
                "deadline_s": m["deadline_s"], "back_end_last_s": m["back_end_last_s"],
                "back_end_max_s": m["back_end_max_s"],
                "deadline_overruns": m["deadline_overruns"], "end_reason": m["end_reason"],
            },
            "sensors": [{"name": s["name"], "accepted": s["accepted"], "missed": s["missed"],
                         "rejected": s["rejected"]} for s in after["sensors"]],
            "queues": [{"name": q["name"], "capacity": q["capacity"], "high_water": q["high_water"],
                        "dropped": q["dropped"]} for q in after["queues"]],
            "server": after["server"],
            "stages_max_ms": {s["name"]: s["max_ms"] for s in after["stages"]},
            # CPU seconds during the load: glossyd's threads by name, and this client.
            "cpu_s": {"glossyd_threads": cpu_delta(cpu_before, cpu_after),
                      "client": round(self_after.user + self_after.system -
                                      self_before.user - self_before.system, 2),
                      "machine_busy": ({k: round(busy_after[k] - busy_before[k], 2)
                                        for k in busy_after}
                                       if busy_before is not None and busy_after is not None
                                       else None),
                      "cores": os.cpu_count()},
        })
        cpu = report["cpu_s"]
        if cpu["machine_busy"] is not None:
            # What other processes of the machine used meanwhile (builds, browsers...): a
            # figure to judge the measurement by, not a pass criterion.
            # (Tick rounding of the three figures makes it a few tenths off; never below 0.)
            cpu["other_processes"] = max(0.0, round(cpu["machine_busy"]["processes"] -
                                                    cpu["client"] -
                                                    sum(cpu["glossyd_threads"].values()), 2))

        # Verdict.
        fails = report["failures"]
        if args.clients > 0 and report["ok_fraction"] < args.min_ok:
            fails.append(f"only {ok200}/{total} requests ({100 * report['ok_fraction']:.1f} %) got "
                         f"200 (< {100 * args.min_ok:g} %); the rest: {report['errors']}")
        if pending:
            fails.append(f"{pending} client(s) did not stop by themselves")
        if m["mode"] == "done":
            fails.append(f"the mission ended (end_reason {m['end_reason']!r}) before the load did: "
                         f"the load did not overlap it for its whole duration (use more --submaps)")
        if m["submaps"] <= m0["submaps"]:
            fails.append(f"no submap closed during the load (submaps {m0['submaps']} -> "
                         f"{m['submaps']}): the deadline check would be vacuous")
        fails += mission_health_failures(after)
        if rc != 0:
            fails.append(f"glossyd exited {rc} on SIGTERM (0 expected)")
        report["pass"] = not fails
        ok = True  # the run completed; the verdict is in report["pass"]
    except Failed as e:
        report["failures"].append(str(e))
    except OverallTimeout:
        report["failures"].append(f"overall timeout: the test ran over {overall_s} s")
    except Exception as e:
        import traceback
        traceback.print_exc()
        report["failures"].append(f"unexpected {type(e).__name__}: {e}")
    finally:
        signal.alarm(0)
        if child is not None:
            child.kill()  # a no-op once it exited

    path = os.path.join(out, "load.json")
    try:
        with open(path + ".tmp", "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2, sort_keys=True)
            f.write("\n")
        os.replace(path + ".tmp", path)
    except OSError as e:
        report["failures"].append(f"cannot write {path}: {e}")
        report["pass"] = False

    if ok:
        lm = report["latency_ms"]
        mi = report["mission"]
        print(f"load_test: {report['requests']} requests in {report['load_wall_s']} s from "
              f"{args.clients} clients: {report['rate_rps']} req/s ({report['ok_rate_rps']} req/s "
              f"with 200); {report['ok_200']} x 200 ({100 * report['ok_fraction']:.2f} %)")
        print(f"  latency of 200s (ms): p50 {lm['p50']}  p90 {lm['p90']}  p99 {lm['p99']}  "
              f"max {lm['max']}  mean {lm['mean']}")
        print(f"  statuses {report['statuses']}; errors by kind {report['errors'] or 'none'}")
        print(f"  mission: submaps {mi['submaps_before']} -> {mi['submaps_after']} of "
              f"{mi['target_submaps']} during the load, mode {mi['mode_before']} -> "
              f"{mi['mode_after']}, pace {mi['pace']}x wall clock (asked {args.time_scale:g}x)")
        print(f"  deadline_s {mi['deadline_s']}  back_end_max_s {mi['back_end_max_s']}  "
              f"back_end_last_s {mi['back_end_last_s']}  deadline_overruns "
              f"{mi['deadline_overruns']}")
        print("  sensors: " + ", ".join(
            f"{s['name']} missed {s['missed']} rejected {sum(s['rejected'].values())}"
            for s in report["sensors"]))
        print("  queues: " + ", ".join(
            f"{q['name']} dropped {q['dropped']} (high water {q['high_water']}/{q['capacity']})"
            for q in report["queues"]))
        print(f"  server: {report['server']}")
        cpu = report["cpu_s"]
        print(f"  CPU s during the load ({cpu['cores']} cores x {report['load_wall_s']} s): "
              f"client {cpu['client']}; glossyd threads {cpu['glossyd_threads']}; other "
              f"processes {cpu.get('other_processes')}; interrupts "
              f"{(cpu['machine_busy'] or {}).get('interrupts')}")
        if cpu.get("other_processes") is not None and cpu["other_processes"] > 0.1 * wall:
            print(f"  note: other processes used {cpu['other_processes']} CPU s during the load: "
                  f"the machine was not quiet, the figures are pessimistic")
        print(f"  glossyd exit code after SIGTERM: {report['glossyd_exit_code']}")
    print(f"  figures written to {path}")
    if report["pass"]:
        print("load_test: PASS")
        if temp is not None:
            shutil.rmtree(mission_out, ignore_errors=True)
        return 0
    for f in report["failures"]:
        print(f"load_test: FAIL {f}", file=sys.stderr)
    if child is not None:
        print(f"load_test: glossyd stderr (tail):\n{child.tail()}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
