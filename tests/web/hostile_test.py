#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""glossyd's status server under hostile clients (issue 16), while a mission flies.

    hostile_test.py GLOSSYD [--out DIR] [--time-scale 4] [--idle 200] [--burst 1000]
                    [--slow 20] [--phase-s 6]

Starts GLOSSYD on a paced simulated mission on 127.0.0.1 (a free port) and, one after the
other, for PHASE_S seconds each:
  slow     SLOW clients ask for the largest answers (/chart.js, /api/map) with a 4 KiB receive
           buffer and read 256 bytes every 0.2 s, and leave at the phase's end;
  idle     IDLE connections opened and left without a byte;
  headers  requests with 100 KiB of headers, 5,000 header lines, a 64 KiB request line, and
           headers that never end;
  burst    BURST short connections, 100 at a time: half send a request and leave without
           reading, half connect and close at once.
During each phase a probe asks for /api/status once a second (2 s timeout) and its latency is
printed: what an operator sees meanwhile. After each phase every hostile connection is closed
and the probe must get 200 again within RECOVER_S seconds.

Passes when the mission met every deadline throughout (deadline_overruns == 0, back_end_max_s
below deadline_s), no sensor sample was missed and no queue dropped, at least one submap closed
during the phases, the server answered the oversized and the unterminated requests with 4xx (or
closed them) within CUTOFF_S seconds, every probe during the slow readers was answered (they
hold no worker: the kernel's socket buffers take the whole answer), the server recovered after
each phase, and glossyd's descriptors came back to what they were before (no connection leaked)
and its resident memory grew by less than 16 MiB. Idle connections are measured, not judged:
each holds a worker until the request timeout, so while they last the probes wait (the
server's design, docs/reliability.md). Writes the
figures to DIR/hostile.json. Exit 0 on pass, 1 on failure. Standard library only; bounded in
count and time (an alarm ends it after 150 s), 127.0.0.1 only.
"""

import argparse
import asyncio
import json
import os
import signal
import socket
import sys
import tempfile
import time

from glossyd_child import GlossydChild
from load_test import Failed, get_status, mission_health_failures

HOST = "127.0.0.1"
CUTOFF_S = 10.0
RECOVER_S = 10.0
RSS_GROWTH_MAX_KB = 16 * 1024


def fd_count(pid):
    return len(os.listdir(f"/proc/{pid}/fd"))


def rss_kb(pid):
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def request(path, extra=""):
    return (f"GET {path} HTTP/1.1\r\nHost: {HOST}\r\n{extra}Connection: close\r\n\r\n"
            ).encode("latin-1")


async def probe_once(port, timeout=2.0):
    """Latency of one GET /api/status in seconds, or None when it failed or timed out."""
    t0 = time.monotonic()
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection(HOST, port), timeout)
        try:
            writer.write(request("/api/status"))
            data = await asyncio.wait_for(reader.read(), timeout - (time.monotonic() - t0))
        finally:
            writer.close()
        return time.monotonic() - t0 if data.startswith(b"HTTP/1.1 200") else None
    except (OSError, asyncio.TimeoutError):
        return None


async def prober(port, stop, out):
    while not stop.is_set():
        out.append(await probe_once(port))
        try:
            await asyncio.wait_for(stop.wait(), 1.0)
        except asyncio.TimeoutError:
            pass


async def recover(port):
    """Seconds until the probe gets 200 again, or None after RECOVER_S."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < RECOVER_S:
        if await probe_once(port) is not None:
            return round(time.monotonic() - t0, 3)
        await asyncio.sleep(0.2)
    return None


def raw_socket(rcvbuf=None):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.setblocking(False)
    return s


async def slow_reader(port, path, phase_s):
    """Seconds until the answer was read to its end or the server cut the connection (None:
    still reading at the phase's end, when the client leaves)."""
    loop = asyncio.get_running_loop()
    s = raw_socket(rcvbuf=4096)
    t0 = time.monotonic()
    try:
        await loop.sock_connect(s, (HOST, port))
        await loop.sock_sendall(s, request(path))
        while time.monotonic() - t0 < phase_s:
            try:
                chunk = await asyncio.wait_for(loop.sock_recv(s, 256), 1.0)
            except asyncio.TimeoutError:
                continue
            if not chunk:
                return time.monotonic() - t0
            await asyncio.sleep(0.2)
        return None
    except (ConnectionResetError, BrokenPipeError):
        return time.monotonic() - t0
    finally:
        s.close()


async def phase_slow(port, n, phase_s):
    paths = ["/chart.js", "/api/map"]
    times = await asyncio.gather(*(slow_reader(port, paths[i % 2], phase_s) for i in range(n)))
    return {"clients": n, "paths": paths,
            "ended_s": [None if t is None else round(t, 2) for t in times]}


async def phase_idle(port, n, phase_s):
    loop = asyncio.get_running_loop()
    socks, refused = [], 0
    for _ in range(n):
        s = raw_socket()
        try:
            await asyncio.wait_for(loop.sock_connect(s, (HOST, port)), 2.0)
            socks.append(s)
        except (OSError, asyncio.TimeoutError):
            refused += 1
            s.close()
    await asyncio.sleep(phase_s)
    # How many the server answered or closed by itself meanwhile (a read returns its answer,
    # b"" or a reset).
    closed_by_server = 0
    for s in socks:
        try:
            s.recv(1)
            closed_by_server += 1
        except BlockingIOError:
            pass
        except OSError:
            closed_by_server += 1
        s.close()
    return {"connections": len(socks), "not_connected": refused,
            "closed_by_server_within_phase": closed_by_server}


async def exchange(port, payload, read_timeout=5.0, shut=True):
    """Sends payload, returns the status code of the answer (0: closed without one, -1: neither
    an answer nor a close within read_timeout)."""
    loop = asyncio.get_running_loop()
    s = raw_socket()
    try:
        await loop.sock_connect(s, (HOST, port))
        try:
            await loop.sock_sendall(s, payload)
        except (BrokenPipeError, ConnectionResetError):
            pass
        if shut:
            try:
                s.shutdown(socket.SHUT_WR)
            except OSError:
                pass
        data = b""
        t0 = time.monotonic()
        closed = False
        while not closed:
            left = read_timeout - (time.monotonic() - t0)
            if left <= 0:
                break
            try:
                chunk = await asyncio.wait_for(loop.sock_recv(s, 65536), left)
            except ConnectionResetError:
                closed = True
                break
            except asyncio.TimeoutError:
                break
            closed = not chunk
            data += chunk
        if data.startswith(b"HTTP/1.1 ") and len(data) >= 12:
            return int(data[9:12])
        return 0 if closed else -1
    finally:
        s.close()


async def phase_headers(port):
    big = "X-Filler: " + "a" * (100 * 1024) + "\r\n"
    many = "".join(f"X-H{i}: v\r\n" for i in range(5000))
    cases = {
        "headers_100k": request("/api/status", big),
        "header_lines_5000": request("/api/status", many),
        "request_line_64k": request("/api/status?" + "q" * 65536),
        # Headers that never end: the server must give up on its own (the request timeout).
        "unterminated": f"GET /api/status HTTP/1.1\r\nHost: {HOST}\r\nX-Slow: ".encode(),
    }
    out = {}
    for name, payload in cases.items():
        t0 = time.monotonic()
        code = await exchange(port, payload, read_timeout=CUTOFF_S, shut=name != "unterminated")
        out[name] = {"status": code, "s": round(time.monotonic() - t0, 2)}
    return out


async def phase_burst(port, n):
    loop = asyncio.get_running_loop()
    counts = {"sent_and_left": 0, "connect_and_close": 0, "not_connected": 0}

    async def one(i):
        s = raw_socket()
        try:
            await asyncio.wait_for(loop.sock_connect(s, (HOST, port)), 2.0)
            if i % 2 == 0:
                await loop.sock_sendall(s, request("/api/status"))
                counts["sent_and_left"] += 1
            else:
                counts["connect_and_close"] += 1
        except (OSError, asyncio.TimeoutError):
            counts["not_connected"] += 1
        finally:
            s.close()

    t0 = time.monotonic()
    for start in range(0, n, 100):
        await asyncio.gather(*(one(i) for i in range(start, min(n, start + 100))))
    counts["s"] = round(time.monotonic() - t0, 2)
    return counts


async def run_phases(port, args, pid):
    phases = {}
    fds_before = fd_count(pid)
    rss_before = rss_kb(pid)
    plan = [("slow", lambda: phase_slow(port, args.slow, args.phase_s)),
            ("idle", lambda: phase_idle(port, args.idle, args.phase_s)),
            ("headers", lambda: phase_headers(port)),
            ("burst", lambda: phase_burst(port, args.burst))]
    for name, run in plan:
        stop = asyncio.Event()
        probes = []
        probe_task = asyncio.create_task(prober(port, stop, probes))
        t0 = time.monotonic()
        result = await run()
        stop.set()
        await probe_task
        result["wall_s"] = round(time.monotonic() - t0, 2)
        result["recovered_after_s"] = await recover(port)
        ok = [p for p in probes if p is not None]
        result["probes"] = {"sent": len(probes), "answered": len(ok),
                            "max_ms": round(1000 * max(ok), 1) if ok else None}
        phases[name] = result
        print(f"hostile_test: {name}: {json.dumps(result)}", flush=True)
    # Descriptors come back once the server's workers have let go (at most a request timeout).
    fds_after = None
    for _ in range(50):
        fds_after = fd_count(pid)
        if fds_after <= fds_before:
            break
        await asyncio.sleep(0.2)
    return phases, {"fds_before": fds_before, "fds_after": fds_after,
                    "rss_kb_before": rss_before, "rss_kb_after": rss_kb(pid)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("glossyd")
    ap.add_argument("--out")
    ap.add_argument("--time-scale", type=float, default=4.0)
    ap.add_argument("--idle", type=int, default=200)
    ap.add_argument("--burst", type=int, default=1000)
    ap.add_argument("--slow", type=int, default=20)
    ap.add_argument("--phase-s", type=float, default=6.0)
    args = ap.parse_args()
    if not (0 < args.idle <= 500 and 0 < args.burst <= 1000 and 0 < args.slow <= 50):
        ap.error("bounded load: --idle 1..500, --burst 1..1000, --slow 1..50")

    def on_alarm(signum, frame):
        raise Failed("overall timeout: the test ran over 150 s")

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(150)
    out = os.path.abspath(args.out or tempfile.mkdtemp(prefix="glossy_hostile_"))
    os.makedirs(out, exist_ok=True)
    report = {"failures": []}
    child = None
    try:
        # Enough submaps to outlast the phases (about 4 x phase_s + recoveries) at this pace.
        submaps = int((4 * args.phase_s + 50) * args.time_scale / 10) + 1
        argv = [os.path.abspath(args.glossyd), "--hal", "sim", "--out", os.path.join(out, "mission"),
                "--submaps", str(submaps), "--time-scale", f"{args.time_scale:g}", "--quiet",
                "--linger", "5", "--set", "web.port=0"]
        print("hostile_test: " + " ".join(argv), flush=True)
        child = GlossydChild(argv)
        port = child.wait_port(20, Failed)
        t0 = time.monotonic()
        while (before := get_status(port))["mission"]["mode"] == "starting":
            if time.monotonic() - t0 > 20:
                raise Failed("the mission did not start within 20 s")
            time.sleep(0.1)
        os.nice(10)  # the clients stand for other machines: below glossyd's mission threads
        # Bounded here as well: the alarm's exception may land in a task of the loop instead.
        try:
            phases, process = asyncio.run(asyncio.wait_for(run_phases(port, args, child.proc.pid),
                                                           120))
        except asyncio.TimeoutError:
            raise Failed("the phases did not end within 120 s")
        if child.proc.poll() is not None:
            raise Failed(f"glossyd exited during the phases with {child.proc.returncode}")
        after = get_status(port)
        rc = child.terminate(15)
        if rc is None:
            raise Failed("glossyd still running 15 s after SIGTERM")
        m0, m = before["mission"], after["mission"]
        report.update({"phases": phases, "process": process, "glossyd_exit_code": rc,
                       "mission": {k: m[k] for k in ("mode", "submaps", "deadline_s",
                                                     "back_end_max_s", "deadline_overruns")},
                       "submaps_during": m["submaps"] - m0["submaps"], "server": after["server"]})
        f = report["failures"]
        if m["mode"] == "done":
            f.append("the mission ended before the phases did")
        if m["submaps"] <= m0["submaps"]:
            f.append("no submap closed during the phases: the deadline check would be vacuous")
        f += mission_health_failures(after)
        for name, r in phases.items():
            if r["recovered_after_s"] is None:
                f.append(f"after {name}: no 200 within {RECOVER_S} s")
        slow = phases["slow"]["probes"]
        if slow["answered"] < slow["sent"]:
            f.append(f"slow readers held the workers: {slow['answered']} of {slow['sent']} "
                     f"probes answered")
        for name, r in phases["headers"].items():
            if not isinstance(r, dict) or "status" not in r:
                continue
            if r["status"] == -1:
                f.append(f"headers {name}: neither answered nor closed within {CUTOFF_S} s")
            elif r["status"] not in (0, 400, 413, 414, 431):
                f.append(f"headers {name}: answered {r['status']} (a 4xx refusal expected)")
            if r["s"] > CUTOFF_S:
                f.append(f"headers {name}: took {r['s']} s")
        if process["fds_after"] > process["fds_before"]:
            f.append(f"descriptors {process['fds_before']} before, {process['fds_after']} after")
        growth = process["rss_kb_after"] - process["rss_kb_before"]
        if growth > RSS_GROWTH_MAX_KB:
            f.append(f"resident memory grew by {growth} KiB")
        if rc != 0:
            f.append(f"glossyd exited {rc} on SIGTERM")
    except Failed as e:
        report["failures"].append(str(e))
    finally:
        signal.alarm(0)
        if child is not None:
            child.kill()
    with open(os.path.join(out, "hostile.json"), "w", encoding="utf-8") as fh:
        json.dump(report, fh, indent=1)
    if "mission" in report:
        print(f"hostile_test: mission {json.dumps(report['mission'])}, submaps during the phases "
              f"{report['submaps_during']}; process {json.dumps(report['process'])}")
    if report["failures"]:
        for f in report["failures"]:
            print(f"hostile_test: FAIL {f}", file=sys.stderr)
        if child is not None:
            print(child.tail(), file=sys.stderr)
        return 1
    print("hostile_test: PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
