#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Functional test of glossyd's status server (docs/status-api.schema.json).

    status_api_test.py GLOSSYD [--schema PATH] [--out DIR] [--keep-going]

Starts GLOSSYD on a short paced simulated mission (4 submaps at 10x wall clock, lingering 20 s
after the end) with the status server on a free port of 127.0.0.1, and while the mission runs
polls /api/status, /api/history, /api/map and /metrics: every JSON response must be valid
against its $defs entry of the schema, the figures must advance (version, submaps, scans,
elapsed time), history and map must keep up with the submap count, and /metrics must expose
every documented family with its type, help text and labels, agreeing with /api/status. Then it
checks response headers, HEAD, and the error answers (404, 405 with Allow, 413 for a body, an
oversized header, an unparsable request line), the final state once the mission is done, and
that SIGTERM ends glossyd with exit code 0.

With --keep-going it records every failed check and goes on (a diagnostic run: every contract
violation in one report). Uses only the standard library, jsonschema and prometheus_client.
Every socket has a timeout, the whole test is bounded (90 s) and glossyd is killed on every
failure path. Exit status 0 when every check passed, 1 with "FAIL <check>: <detail>"
otherwise, 2 for a usage error.
"""

import argparse
import collections
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

from glossyd_child import REPO_ROOT, GlossydChild

import jsonschema
from prometheus_client.parser import text_string_to_metric_families

HOST = "127.0.0.1"
OVERALL_TIMEOUT_S = 90
PORT_TIMEOUT_S = 20
MISSION_TIMEOUT_S = 40  # from the port line to mode "done"
SOCKET_TIMEOUT_S = 5
POLL_INTERVAL_S = 0.25
SUBMAPS = 4
# A submap every 4 s of wall clock. The front end publishes the snapshot every 10 scans (every
# 0.4 s at 2.5x) and after every back end, whatever the back end is doing (docs/runtime.md).
# At 5x (2 s a submap) an ASan build once saw the version advance in 20 of 108 polls (twice in
# four runs), measured then over the shorter window between one poll's end and the next one's
# start.
TIME_SCALE = 2.5
LINGER_S = 20
SUBMAP_MISSION_S = 10.0  # 100 sonar scans at 10 Hz

METHODS_NOT_ALLOWED = ["POST", "PUT", "DELETE", "PATCH", "OPTIONS"]
ASSETS = {
    "/": "text/html",
    "/app.js": "javascript",
    "/style.css": "text/css",
    "/chart.js": "javascript",
}
API = ["/api/status", "/api/history", "/api/map", "/api/schema"]

# name -> (type, label names). Counter names are the sample names (with _total).
COUNTERS = {
    "glossy_mission_submaps_total": (),
    "glossy_mission_scans_total": (),
    "glossy_deadline_overruns_total": (),
    "glossy_loop_closures_attempted_total": (),
    "glossy_loop_closures_accepted_total": (),
    "glossy_loop_closures_rejected_total": ("reason",),
    "glossy_memory_refused_total": ("line", "kind"),
    "glossy_heap_allocations_after_seal_total": (),
    "glossy_queue_dropped_total": ("queue",),
    "glossy_stage_runs_total": ("stage",),
    "glossy_sensor_accepted_total": ("stream",),
    "glossy_sensor_missed_total": ("stream",),
    "glossy_sensor_rejected_total": ("stream", "reason"),
    "glossy_web_requests_total": (),
    "glossy_web_errors_total": (),
    "glossy_capacity_refused_total": ("capacity",),
}
GAUGES = {
    "glossy_mission_elapsed_seconds": (),
    "glossy_mission_mode": ("mode",),
    "glossy_mission_deadline_seconds": (),
    "glossy_back_end_last_seconds": (),
    "glossy_back_end_max_seconds": (),
    "glossy_uncertainty_ratio": (),
    "glossy_uncertainty_d_opt": (),
    "glossy_uncertainty_d_opt_allowed": (),
    "glossy_map_voxels": ("state",),
    "glossy_map_observed_ratio": (),
    "glossy_memory_capacity_bytes": ("line", "kind"),
    "glossy_memory_used_bytes": ("line", "kind"),
    "glossy_memory_high_water_bytes": ("line", "kind"),
    "glossy_queue_capacity_items": ("queue",),
    "glossy_queue_depth_items": ("queue",),
    "glossy_queue_high_water_items": ("queue",),
    "glossy_stage_last_seconds": ("stage",),
    "glossy_stage_mean_seconds": ("stage",),
    "glossy_stage_max_seconds": ("stage",),
    "glossy_sensor_age_seconds": ("stream",),
    "glossy_capacity_items": ("capacity",),
    "glossy_capacity_used_items": ("capacity",),
    "glossy_capacity_high_water_items": ("capacity",),
    "glossy_fault_active": ("fault",),
    "glossy_fault_samples": ("fault",),
    "glossy_fault_seconds": ("fault",),
}
MODES = ["starting", "explore", "revisit", "hold", "done"]


class CheckFailed(Exception):
    def __init__(self, check, detail):
        super().__init__(f"{check}: {detail}")
        self.check = check
        self.detail = detail


class OverallTimeout(Exception):
    pass


PASSED = collections.Counter()
NOTES = []
KEEP_GOING = False  # --keep-going: record failed checks (first detail and count) and go on
FAILED = collections.OrderedDict()  # check name -> [first detail, count]


def check(cond, name, detail=""):
    if not cond:
        if not KEEP_GOING:
            raise CheckFailed(name, detail)
        if name in FAILED:
            FAILED[name][1] += 1
        else:
            FAILED[name] = [detail, 1]
            print(f"  FAILED {name}: {detail}", flush=True)
        return False
    PASSED[name] += 1
    return True


class soft:
    """With --keep-going, a CheckFailed raised in the block is recorded and the test goes on."""

    def __enter__(self):
        return self

    def __exit__(self, typ, val, tb):
        if typ is CheckFailed and KEEP_GOING:
            check(False, val.check, val.detail)
            return True
        return False


def note(text):
    NOTES.append(text)
    print(f"  note: {text}", flush=True)


# ---------------------------------------------------------------------------------------------
# glossyd as a child process


# ---------------------------------------------------------------------------------------------
# HTTP


class Response:
    def __init__(self, status, reason, headers, body, raw_head=""):
        self.status = status
        self.reason = reason
        self.headers = headers  # list of (name, value)
        self.body = body
        self.raw_head = raw_head

    def header(self, name):
        values = [v for k, v in self.headers if k.lower() == name.lower()]
        return ", ".join(values) if values else None

    def header_map(self):
        out = {}
        for k, v in self.headers:
            out.setdefault(k.lower(), []).append(v)
        return out


def get(port, path):
    """GET `path` on a fresh connection (Connection: close)."""
    try:
        return raw_request(port, request_bytes("GET", path, port), f"GET {path}")
    except OSError as e:
        raise CheckFailed(f"GET {path}", f"request failed: {type(e).__name__}: {e}")


def raw_request(port, data, name, head_only=False, timeout=SOCKET_TIMEOUT_S):
    """Sends `data` as is on a new socket and reads one response: the status line and headers,
    then Content-Length bytes, a chunked body, or everything until the server closes. With
    `head_only`, reads until the server closes (or 1 s of silence) and returns what followed
    the headers as the body. A response that does not start within `timeout` fails `name`."""
    s = socket.create_connection((HOST, port), timeout=timeout)
    try:
        s.settimeout(timeout)
        send_error = None
        try:
            s.sendall(data)
        except (BrokenPipeError, ConnectionResetError) as e:
            send_error = e  # the server may answer and close before reading everything
        buf = b""
        deadline = time.monotonic() + timeout
        while b"\r\n\r\n" not in buf:
            if time.monotonic() > deadline:
                raise CheckFailed(name, f"no complete response header within {timeout} s "
                                  f"(got {buf[:200]!r})")
            try:
                chunk = s.recv(65536)
            except socket.timeout:
                raise CheckFailed(name, f"the connection hung: no response within {timeout} s "
                                  f"(got {buf[:200]!r})")
            except ConnectionResetError:
                raise CheckFailed(name, f"connection reset before a complete response "
                                  f"(got {buf[:200]!r}; send error {send_error!r})")
            if not chunk:
                raise CheckFailed(name, f"connection closed before a complete response "
                                  f"(got {buf[:200]!r}; send error {send_error!r})")
            buf += chunk
        head, rest = buf.split(b"\r\n\r\n", 1)
        lines = head.decode("latin-1").split("\r\n")
        m = re.match(r"^HTTP/1\.[01] (\d{3})(?: (.*))?$", lines[0])
        if not m:
            raise CheckFailed(name, f"bad status line {lines[0]!r}")
        headers = []
        for line in lines[1:]:
            k, sep, v = line.partition(":")
            if not sep:
                raise CheckFailed(name, f"bad response header line {line!r}")
            headers.append((k.strip(), v.strip()))
        resp = Response(int(m.group(1)), m.group(2) or "", headers, b"", lines[0])
        if head_only:
            s.settimeout(1.0)
            body = rest
            try:
                while True:
                    chunk = s.recv(65536)
                    if not chunk:
                        break
                    body += chunk
            except (socket.timeout, ConnectionResetError):
                pass
            resp.body = body
            return resp
        length = resp.header("Content-Length")
        chunked = "chunked" in (resp.header("Transfer-Encoding") or "").lower()
        body = rest
        reset = None
        try:
            if length is not None and not chunked:
                n = int(length)
                while len(body) < n:
                    chunk = s.recv(65536)
                    if not chunk:
                        break
                    body += chunk
                body = body[:n]
            elif chunked:
                while not body.endswith(b"0\r\n\r\n"):
                    chunk = s.recv(65536)
                    if not chunk:
                        break
                    body += chunk
                body = dechunk(body)
            else:
                while True:
                    chunk = s.recv(65536)
                    if not chunk:
                        break
                    body += chunk
        except socket.timeout:
            raise CheckFailed(name, f"the connection hung while reading the body "
                              f"(status {resp.status}, {len(body)} bytes so far)")
        except ConnectionResetError as e:
            reset = e  # fine once the whole body was read (checked below)
        if length is not None and not chunked and len(body) < int(length):
            raise CheckFailed(name, f"short body: {len(body)} of Content-Length {length} bytes "
                              f"({'connection reset' if reset else 'connection closed'})")
        if chunked and reset is not None:
            raise CheckFailed(name, f"connection reset in a chunked body ({len(body)} bytes)")
        resp.body = body
        return resp
    finally:
        s.close()


def dechunk(data):
    out = b""
    while data:
        size_line, _, data = data.partition(b"\r\n")
        size = int(size_line.split(b";")[0], 16)
        if size == 0:
            break
        out += data[:size]
        data = data[size + 2:]
    return out


def request_bytes(method, path, port, extra=(), body=b""):
    lines = [f"{method} {path} HTTP/1.1", f"Host: {HOST}:{port}", "Connection: close"]
    lines += list(extra)
    return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body


# ---------------------------------------------------------------------------------------------
# checks


class Validators:
    def __init__(self, schema):
        try:
            jsonschema.Draft202012Validator.check_schema(schema)
        except jsonschema.SchemaError as e:
            raise CheckFailed("schema is valid", e.message)
        PASSED["schema is valid"] += 1
        self.by_def = {}
        for d in ("status", "history", "map"):
            check(d in schema.get("$defs", {}), "schema has $defs", d)
            self.by_def[d] = jsonschema.Draft202012Validator(
                {"$ref": f"#/$defs/{d}", "$defs": schema["$defs"]})

    def validate(self, d, doc, what):
        errors = sorted(self.by_def[d].iter_errors(doc), key=lambda e: list(e.absolute_path))
        if errors:
            e = errors[0]
            where = "/".join(str(p) for p in e.absolute_path) or "(root)"
            raise CheckFailed(f"{what} matches $defs/{d}",
                              f"{len(errors)} error(s); first at {where}: {e.message[:300]}")
        PASSED[f"{what} matches $defs/{d}"] += 1


def check_common_headers(resp, what):
    csp = resp.header("Content-Security-Policy")
    check(csp is not None and csp.strip().startswith("default-src 'none'"),
          "Content-Security-Policy header", f"{what}: {csp!r}")
    nosniff = resp.header("X-Content-Type-Options")
    check(nosniff is not None and nosniff.strip().lower() == "nosniff",
          "X-Content-Type-Options: nosniff", f"{what}: {nosniff!r}")


def check_headers(resp, path, what=None):
    what = what or f"GET {path}"
    check_common_headers(resp, what)
    ctype = (resp.header("Content-Type") or "").lower()
    cache = (resp.header("Cache-Control") or "").lower()
    if path.startswith("/api/") or path == "/metrics":
        check("no-store" in cache, "Cache-Control: no-store", f"{what}: {cache!r}")
    if path.startswith("/api/"):
        json_type = "application/schema+json" if path == "/api/schema" else "application/json"
        check(ctype.startswith(json_type), "Content-Type of /api/*", f"{what}: {ctype!r}")
    elif path == "/metrics":
        check(ctype.startswith("text/plain") and "version=0.0.4" in ctype.replace(" ", ""),
              "Content-Type of /metrics", f"{what}: {ctype!r}")
    elif path in ASSETS:
        check(ASSETS[path] in ctype, f"Content-Type of {path}", f"{what}: {ctype!r}")


def get_json(port, path, validators, d, seen_503):
    r = get(port, path)
    if r.status == 503 and not seen_503.get(path + ":ok"):
        # Before the first publish the server may not have a snapshot yet.
        seen_503[path] = seen_503.get(path, 0) + 1
        check_headers(r, path, f"GET {path} (503)")
        return None
    check(r.status == 200, f"GET {path} is 200", f"status {r.status} {r.reason}: {r.body[:200]!r}")
    seen_503[path + ":ok"] = True
    check_headers(r, path)
    try:
        doc = json.loads(r.body)
    except ValueError as e:
        raise CheckFailed(f"GET {path} is JSON", f"{e}: {r.body[:200]!r}")
    validators.validate(d, doc, f"GET {path}")
    return doc


def parse_metrics(text, what):
    """Parses /metrics, checks every family of the contract (type, HELP, TYPE, labels, counter
    sample names), and returns {sample name: [(labels, value)]}."""
    try:
        families = list(text_string_to_metric_families(text))
    except Exception as e:  # the parser raises ValueError and others on malformed text
        raise CheckFailed("/metrics parses", f"{what}: {type(e).__name__}: {e}")
    PASSED["/metrics parses"] += 1
    helps, types = set(), {}
    for line in text.splitlines():
        parts = line.split(None, 3)
        if len(parts) >= 3 and parts[0] == "#" and parts[1] == "HELP":
            helps.add(parts[2])
            check(len(parts) == 4 and parts[3].strip(), "# HELP has text", f"{what}: {line!r}")
        elif len(parts) >= 3 and parts[0] == "#" and parts[1] == "TYPE":
            check(len(parts) == 4, "# TYPE has a type", f"{what}: {line!r}")
            types[parts[2]] = parts[3].strip()
    by_name = {}
    for f in families:
        check(f.name not in by_name, "no duplicate metric family", f"{what}: {f.name}")
        by_name[f.name] = f
        check(f.type != "unknown" and f.type != "untyped", "every family has # TYPE",
              f"{what}: {f.name} (samples {[s.name for s in f.samples][:3]})")
        names = {f.name, f.name + "_total"}
        check(bool(names & helps), "every family has # HELP", f"{what}: {f.name}")
        check(bool(names & set(types)), "every family has # TYPE", f"{what}: {f.name}")
    samples = {}
    for name, labels in list(COUNTERS.items()) + list(GAUGES.items()):
        typ = "counter" if name in COUNTERS else "gauge"
        fname = name[:-len("_total")] if typ == "counter" else name
        f = by_name.get(fname)
        if not check(f is not None, "metric family exists", f"{what}: {name} ({typ}) is missing"):
            continue
        check(f.type == typ, "metric family type", f"{what}: {name} is {f.type}, expected {typ}")
        for s in f.samples:
            if typ == "counter":
                check(s.name == name, "counter sample names end with _total",
                      f"{what}: sample {s.name} of {name}")
            check(set(s.labels) == set(labels), "metric labels",
                  f"{what}: {s.name}{s.labels} has labels {sorted(s.labels)}, "
                  f"expected {sorted(labels)}")
            if typ == "counter":
                check(not math.isnan(s.value) and s.value >= 0, "counters are >= 0",
                      f"{what}: {s.name}{s.labels} = {s.value}")
            samples.setdefault(name, []).append((s.labels, s.value))
        if not labels:
            check(len(f.samples) == 1, "unlabelled family has one sample",
                  f"{what}: {name} has {len(f.samples)}")
    modes = samples.get("glossy_mission_mode", [])
    check(sorted(l["mode"] for l, _ in modes) == sorted(MODES),
          "glossy_mission_mode has every mode",
          f"{what}: {sorted(l['mode'] for l, _ in modes)}")
    ones = [l["mode"] for l, v in modes if v == 1]
    check(len(ones) == 1 and all(v in (0, 1) for _, v in modes),
          "glossy_mission_mode is 1 for one mode, 0 for the others", f"{what}: {modes}")
    states = sorted(l["state"] for l, _ in samples.get("glossy_map_voxels", []))
    check(states == ["free", "known", "occupied"], "glossy_map_voxels states",
          f"{what}: {states}")
    return samples


def one(samples, name, **labels):
    vals = [v for l, v in samples.get(name, []) if all(l.get(k) == x for k, x in labels.items())]
    if len(vals) != 1:
        raise CheckFailed("metric sample present", f"{name}{labels}: {len(vals)} samples")
    return vals[0]


def metric_mode(samples):
    return [l["mode"] for l, v in samples["glossy_mission_mode"] if v == 1][0]


def close(a, b, rel=1e-6, abs_=1e-9):
    if a is None or b is None:
        return a is None and (b is None or math.isnan(b))
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_)


def cross_check(samples, s1, s2, what, exact=False):
    """Metrics scraped between status s1 and s2 (the same snapshot when `exact`)."""
    pairs = [
        ("glossy_mission_submaps_total", lambda s: s["mission"]["submaps"], 1),
        ("glossy_mission_scans_total", lambda s: s["mission"]["scans"], 20),
        ("glossy_deadline_overruns_total", lambda s: s["mission"]["deadline_overruns"], 1),
        ("glossy_loop_closures_attempted_total", lambda s: s["loop_closures"]["attempted"], 3),
        ("glossy_loop_closures_accepted_total", lambda s: s["loop_closures"]["accepted"], 1),
        ("glossy_heap_allocations_after_seal_total",
         lambda s: s["memory"]["heap_allocations_after_seal"], None),
    ]
    for name, field, slack in pairs:
        m = one(samples, name)
        lo, hi = field(s1), field(s2)
        if exact:
            check(m == hi, "metrics agree with /api/status", f"{what}: {name} = {m}, status {hi}")
        elif slack is not None:
            check(lo - slack <= m <= hi, "metrics agree with /api/status",
                  f"{what}: {name} = {m}, status before {lo}, after {hi} (slack {slack})")
    check(metric_mode(samples) in (s1["mission"]["mode"], s2["mission"]["mode"]),
          "glossy_mission_mode agrees with /api/status",
          f"{what}: metric {metric_mode(samples)}, status {s1['mission']['mode']} / "
          f"{s2['mission']['mode']}")
    check(close(s2["mission"]["deadline_s"], one(samples, "glossy_mission_deadline_seconds")),
          "glossy_mission_deadline_seconds agrees with /api/status",
          f"{what}: {one(samples, 'glossy_mission_deadline_seconds')} vs "
          f"{s2['mission']['deadline_s']}")
    # The label sets name what /api/status lists.
    for metric, key, label in [("glossy_sensor_accepted_total", "sensors", "stream"),
                               ("glossy_queue_depth_items", "queues", "queue"),
                               ("glossy_stage_runs_total", "stages", "stage")]:
        got = sorted(l[label] for l, _ in samples[metric])
        want = sorted(x["name"] for x in s2[key])
        check(got == want, f"{metric} labels name /api/status {key}", f"{what}: {got} vs {want}")
    got = sorted(l["line"] for l, _ in samples["glossy_memory_capacity_bytes"])
    want = sorted(x["name"] for x in s2["memory"]["lines"])
    check(got == want, "glossy_memory_capacity_bytes lines name /api/status memory lines",
          f"{what}: {got} vs {want}")
    if exact:
        for line in s2["memory"]["lines"]:
            m = [v for l, v in samples["glossy_memory_capacity_bytes"] if l["line"] == line["name"]]
            check(m == [line["capacity"]], "glossy_memory_capacity_bytes agrees with /api/status",
                  f"{what}: {line['name']}: {m} vs {line['capacity']}")
        for key, name in [("known_voxels", "known"), ("occupied_voxels", "occupied"),
                          ("free_voxels", "free")]:
            v = one(samples, "glossy_map_voxels", state=name)
            check(v == s2["map"][key], "glossy_map_voxels agrees with /api/status",
                  f"{what}: {name} {v} vs {s2['map'][key]}")
        check(close(s2["uncertainty"]["u_r"], one(samples, "glossy_uncertainty_ratio"), rel=1e-5),
              "glossy_uncertainty_ratio agrees with /api/status u_r",
              f"{what}: {one(samples, 'glossy_uncertainty_ratio')} vs {s2['uncertainty']['u_r']}")
        for sensor in s2["sensors"]:
            v = one(samples, "glossy_sensor_missed_total", stream=sensor["name"])
            check(v == sensor["missed"], "glossy_sensor_missed_total agrees with /api/status",
                  f"{what}: {sensor['name']} {v} vs {sensor['missed']}")
        for q in s2["queues"]:
            v = one(samples, "glossy_queue_dropped_total", queue=q["name"])
            check(v == q["dropped"], "glossy_queue_dropped_total agrees with /api/status",
                  f"{what}: {q['name']} {v} vs {q['dropped']}")


def history_count(h):
    return len(h["submaps"]) + h["not_kept"]


def check_history_entries(h, what):
    idx = [e["submap"] for e in h["submaps"]]
    check(idx == list(range(len(idx))), "history submaps numbered 0..n-1", f"{what}: {idx}")
    n_stages = len(h["stage_names"])
    for e in h["submaps"]:
        check(len(e["stage_ms"]) == n_stages, "history stage_ms has one entry per stage name",
              f"{what}: submap {e['submap']}: {len(e['stage_ms'])} vs {n_stages}")


# ---------------------------------------------------------------------------------------------
# phases


def poll_while_running(port, validators):
    """Polls the four endpoints until mode is "done"; returns the last (status, samples) and
    figures for the summary."""
    seen_503 = {}
    prev = None  # (status after, metrics samples) of the previous poll
    polls = 0
    max_running_submaps = 0
    running_polls = advanced_polls = elapsed_advanced = 0
    modes_seen = []
    exact_history = 0
    history_checks = 0
    start = time.monotonic()
    while True:
        if time.monotonic() - start > MISSION_TIMEOUT_S:
            raise CheckFailed("mission reaches mode done",
                              f"not done {MISSION_TIMEOUT_S} s after the port line "
                              f"(last status: {prev[0]['mission'] if prev else None})")
        t0 = time.monotonic()
        s1 = get_json(port, "/api/status", validators, "status", seen_503)
        h = get_json(port, "/api/history", validators, "history", seen_503)
        mp = get_json(port, "/api/map", validators, "map", seen_503)
        rm = get(port, "/metrics")
        s2 = get_json(port, "/api/status", validators, "status", seen_503)
        if rm.status == 503 and s2 is None:
            time.sleep(POLL_INTERVAL_S)
            continue
        check(rm.status == 200, "GET /metrics is 200", f"status {rm.status}: {rm.body[:200]!r}")
        check_headers(rm, "/metrics")
        if s1 is None or h is None or mp is None or s2 is None:
            time.sleep(POLL_INTERVAL_S)
            continue
        polls += 1
        what = f"poll {polls}"
        samples = parse_metrics(rm.body.decode("utf-8"), what)
        m1, m2 = s1["mission"], s2["mission"]
        for m in (m1, m2):
            if not modes_seen or modes_seen[-1] != m["mode"]:
                modes_seen.append(m["mode"])
        check(m1["target_submaps"] == SUBMAPS, "mission.target_submaps is --submaps",
              f"{m1['target_submaps']} vs {SUBMAPS}")
        check(m1["hal_backend"] == "sim", "mission.hal_backend is sim", m1["hal_backend"])
        check(m1["deadline_s"] is not None and
              math.isclose(m1["deadline_s"], SUBMAP_MISSION_S / TIME_SCALE, rel_tol=0.01),
              "mission.deadline_s is submap duration / time scale",
              f"{m1['deadline_s']} vs {SUBMAP_MISSION_S / TIME_SCALE}")
        # Within one poll: nothing goes backwards.
        check(s1["version"] <= s2["version"], "status version never decreases",
              f"{what}: {s1['version']} then {s2['version']}")
        for k in ("submaps", "scans"):
            check(m1[k] <= m2[k], f"mission.{k} never decreases", f"{what}: {m1[k]} then {m2[k]}")
        # Between polls: the mission advances.
        if prev is not None:
            p, psamples = prev
            pm = p["mission"]
            # Running: between the first scan and the last submap (once the last submap closed,
            # mission time stops while glossyd writes its outputs, until mode "done").
            running = (pm["mode"] not in ("starting", "done") and m1["mode"] != "done" and
                       pm["submaps"] < pm["target_submaps"])
            # The snapshot is published every 10 scans and after each back end, so a poll may
            # see the same version as the one before: it never goes back, and from one poll's
            # last document to the next one's (a whole poll period, at least 0.25 s) it
            # advances in most polls (below).
            check(s1["version"] >= p["version"], "status version never decreases",
                  f"{what}: {p['version']} then {s1['version']}")
            if running:
                running_polls += 1
                advanced_polls += s2["version"] > p["version"]
            for k in ("submaps", "scans"):
                check(pm[k] <= m1[k], f"mission.{k} never decreases",
                      f"{what}: {pm[k]} then {m1[k]}")
            check(pm["elapsed_s"] is not None and m1["elapsed_s"] is not None and
                  pm["elapsed_s"] <= m1["elapsed_s"], "mission.elapsed_s never decreases",
                  f"{what}: {pm['elapsed_s']} then {m1['elapsed_s']}")
            if running:
                elapsed_advanced += m2["elapsed_s"] > pm["elapsed_s"]
            wr, pwr = (one(samples, "glossy_web_requests_total"),
                       one(psamples, "glossy_web_requests_total"))
            check(wr > pwr, "glossy_web_requests_total increases",
                  f"{what}: {pwr} then {wr}")
            for name in COUNTERS:
                for labels, v in psamples.get(name, []):
                    now = [x for l, x in samples.get(name, []) if l == labels]
                    check(not now or now[0] >= v, "counters never decrease",
                          f"{what}: {name}{labels}: {v} then {now[0] if now else None}")
        # History and map keep up with the submap count (within one).
        n = history_count(h)
        history_checks += 1
        if m1["submaps"] == m2["submaps"] == n:
            exact_history += 1
        check(m1["submaps"] - 1 <= n <= m2["submaps"] + 1, "history length is submaps (within one)",
              f"{what}: history {n}, status submaps {m1['submaps']} / {m2['submaps']}")
        check_history_entries(h, what)
        check(m1["submaps"] - 1 <= mp["submaps"] <= m2["submaps"] + 1,
              "map.submaps is submaps (within one)",
              f"{what}: map {mp['submaps']}, status {m1['submaps']} / {m2['submaps']}")
        check(len(mp["occupied"]) == mp["nx"] * mp["ny"], "map occupied has nx * ny cells",
              f"{what}: {len(mp['occupied'])} vs {mp['nx']} x {mp['ny']}")
        cross_check(samples, s1, s2, what)
        if m2["mode"] != "done":
            max_running_submaps = max(max_running_submaps, m2["submaps"])
        if m1["mode"] != "done":
            max_running_submaps = max(max_running_submaps, m1["submaps"])
        prev = (s2, samples)
        if m2["mode"] == "done":
            break
        time.sleep(max(0.0, POLL_INTERVAL_S - (time.monotonic() - t0)))
    # A publication every 0.4 s (10 scans at --time-scale 2.5) and windows of a whole poll
    # period (0.25 s and the requests' time; longer when requests are slow) give a new version
    # in at least about 62 % of the polls, more with the back ends' publications; most polls is
    # the bound. (Counted from the next poll's first document, the window was only the sleep
    # between polls, and a clean-clone CI run beside a build saw 23 of 48.)
    check(advanced_polls >= 3 and 2 * advanced_polls >= running_polls,
          "status version advances in most polls while the mission runs",
          f"{advanced_polls} of {running_polls} polls")
    check(elapsed_advanced >= 3 and 2 * elapsed_advanced >= running_polls,
          "mission.elapsed_s advances in most polls while the mission runs",
          f"{elapsed_advanced} of {running_polls} polls")
    check(max_running_submaps >= 2, "submaps reaches 2 while the mission runs",
          f"highest submaps seen before mode done: {max_running_submaps} in {polls} polls")
    check(polls >= 3, "at least 3 polls while the mission runs", f"{polls}")
    for path, n in seen_503.items():
        if not path.endswith(":ok"):
            note(f"{path} answered 503 {n} time(s) before its first 200")
    return {"polls": polls, "modes": modes_seen, "max_running_submaps": max_running_submaps,
            "history_exact": f"{exact_history}/{history_checks}",
            "advanced": f"{advanced_polls}/{running_polls}",
            "elapsed_advanced": f"{elapsed_advanced}/{running_polls}"}


def check_resources(port, schema):
    """Every page, asset and document: 200, headers; /api/schema is the schema file."""
    bodies = {}
    for path in list(ASSETS) + API + ["/metrics"]:
        with soft():
            r = get(port, path)
            check(r.status == 200, f"GET {path} is 200", f"status {r.status} {r.reason}")
            check(len(r.body) > 0, f"GET {path} has a body", "empty")
            check_headers(r, path)
            length = r.header("Content-Length")
            check(length is not None and int(length) == len(r.body),
                  "Content-Length is the body's length", f"GET {path}: {length} vs {len(r.body)}")
            bodies[path] = r
    if "/api/schema" not in bodies:
        return bodies
    try:
        served = json.loads(bodies["/api/schema"].body)
    except ValueError as e:
        raise CheckFailed("GET /api/schema is JSON", str(e))
    check(served == schema, "GET /api/schema equals the schema file",
          "the served document differs from the file")
    return bodies


def same_headers(get_resp, head_resp, what):
    skip = {"date", "content-length", "connection", "keep-alive", "transfer-encoding"}
    g = {k: v for k, v in get_resp.header_map().items() if k not in skip}
    h = {k: v for k, v in head_resp.header_map().items() if k not in skip}
    check(g == h, "HEAD has the headers of GET", f"{what}: GET {g} vs HEAD {h}")


def check_head(port):
    for path in ["/", "/app.js", "/chart.js", "/api/status", "/api/schema", "/metrics",
                 "/does-not-exist"]:
        with soft():
            check_head_of(port, path)


def check_head_of(port, path):
    g = raw_request(port, request_bytes("GET", path, port), f"GET {path}")
    h = raw_request(port, request_bytes("HEAD", path, port), f"HEAD {path}", head_only=True)
    check(h.status == g.status, "HEAD has the status of GET",
          f"{path}: GET {g.status}, HEAD {h.status}")
    check(h.body == b"", "HEAD has no body", f"{path}: {len(h.body)} bytes: {h.body[:80]!r}")
    same_headers(g, h, f"HEAD {path}")
    if g.status == 200:
        check_headers(h, path, f"HEAD {path}")


def check_errors(port):
    """404, 405 + Allow, 413, oversized headers, unparsable requests. Returns figures."""
    figures = {"allow": None}
    for path in ["/does-not-exist", "/api/does-not-exist", "/api/statusx", "/metrics/x"]:
        with soft():
            r = raw_request(port, request_bytes("GET", path, port), f"GET {path}")
            check(r.status == 404, "unknown path is 404", f"GET {path}: {r.status} {r.reason}")
            check_common_headers(r, f"GET {path} (404)")
    for path in ["/api/status", "/", "/metrics", "/does-not-exist"]:
        for method in METHODS_NOT_ALLOWED:
            with soft():
                extra = ["Content-Length: 0"] if method in ("POST", "PUT", "PATCH") else []
                r = raw_request(port, request_bytes(method, path, port, extra), f"{method} {path}")
                check(r.status == 405, "other methods are 405",
                      f"{method} {path}: {r.status} {r.reason}")
                allow = figures["allow"] = r.header("Allow")
                tokens = sorted(t.strip().upper() for t in (allow or "").split(",") if t.strip())
                check(tokens == ["GET", "HEAD"], "405 has Allow: GET, HEAD",
                      f"{method} {path}: Allow {allow!r}")
                check_common_headers(r, f"{method} {path} (405)")

    body = b'{"x": 1}\n'
    for path in ["/api/status", "/"]:
        with soft():
            data = request_bytes("GET", path, port, [f"Content-Length: {len(body)}"], body)
            r = raw_request(port, data, f"GET {path} with a body")
            check(r.status == 413, "a request with a body is 413",
                  f"GET {path} with Content-Length {len(body)}: {r.status} {r.reason}")
            check_common_headers(r, f"GET {path} with a body (413)")

    figures["oversized_header"] = {}
    for kib in (16, 64):
        with soft():
            label = f"{kib} KiB header"
            figures["oversized_header"][label] = "no answer"
            t0 = time.monotonic()
            big = "X-Padding: " + "a" * (kib * 1024)
            r = raw_request(port, request_bytes("GET", "/api/status", port, [big]),
                            f"GET /api/status with a {label}")
            figures["oversized_header"][label] = (f"{r.status} {r.reason} in "
                                                  f"{1000 * (time.monotonic() - t0):.0f} ms")
            # Within Civetweb's read buffer (4 x the limit, at least 32 KiB) the server answers
            # 413 itself; beyond it Civetweb refuses the request as malformed (400). Either
            # way it is refused at once, with the server's headers (docs/status-api.md).
            allowed = (413, 431) if kib * 1024 < 32 * 1024 else (400, 413, 431)
            check(r.status in allowed, f"a {label} (limit 8 KiB) is refused with {allowed}",
                  f"{label}: {r.status} {r.reason}")
            check_common_headers(r, label)
    figures["many_headers"] = "no answer"
    with soft():
        many = [f"X-H{i}: {'b' * 100}" for i in range(120)]  # ~12.5 KiB over many lines
        t0 = time.monotonic()
        r = raw_request(port, request_bytes("GET", "/api/status", port, many),
                        "GET /api/status with 12 KiB of headers")
        figures["many_headers"] = (f"{r.status} {r.reason} in "
                                   f"{1000 * (time.monotonic() - t0):.0f} ms")
        check(r.status in (413, 431), "12 KiB of request headers is 413 or 431",
              f"{r.status} {r.reason}")
        check_common_headers(r, "12 KiB of headers")

    garbage = {"GARBAGE": b"GARBAGE\r\n\r\n", "THIS IS NOT HTTP": b"THIS IS NOT HTTP\r\n\r\n"}
    figures["garbage"] = {}
    for label, data in garbage.items():
        with soft():
            figures["garbage"][label] = "no answer"
            r = raw_request(port, data, f"request line {label!r}")
            figures["garbage"][label] = f"{r.status} {r.reason}"
            check(r.status == 400, "an unparsable request is 400",
                  f"{label!r}: {r.status} {r.reason}")
            check_common_headers(r, f"{label!r} (400)")

    # The server still answers after all of that.
    r = get(port, "/api/status")
    check(r.status == 200, "server answers after the bad requests", f"{r.status}")
    return figures


def check_done(port, validators):
    seen = {"/api/status:ok": True, "/api/history:ok": True, "/api/map:ok": True}
    s1 = get_json(port, "/api/status", validators, "status", seen)
    h = get_json(port, "/api/history", validators, "history", seen)
    mp = get_json(port, "/api/map", validators, "map", seen)
    rm = get(port, "/metrics")
    s2 = get_json(port, "/api/status", validators, "status", seen)
    m = s2["mission"]
    check(m["mode"] == "done", "mode is done at the end", m["mode"])
    check(m["end_reason"] == "submaps", "end_reason is submaps", repr(m["end_reason"]))
    check(m["submaps"] == SUBMAPS, "the mission closed --submaps submaps", f"{m['submaps']}")
    check(s1["version"] == s2["version"], "status version is stable once done",
          f"{s1['version']} then {s2['version']}")
    check(len(h["submaps"]) == SUBMAPS and h["not_kept"] == 0,
          "history has one entry per submap at the end",
          f"{len(h['submaps'])} entries, not_kept {h['not_kept']}, submaps {SUBMAPS}")
    check_history_entries(h, "done")
    el = [e["elapsed_s"] for e in h["submaps"]]
    check(all(a is not None and b is not None and a < b for a, b in zip(el, el[1:])),
          "history elapsed_s increases", f"{el}")
    check(mp["submaps"] == SUBMAPS, "map.submaps is the submap count at the end",
          f"{mp['submaps']}")
    lines = s2["memory"]["lines"]
    names = [l["name"] for l in lines]
    graph = [l for l in lines if l["name"] == "slam.graph"]
    check(len(graph) == 1 and graph[0]["capacity"] > 0,
          "memory lines include slam.graph, capacity > 0",
          f"{names}")
    check(all(isinstance(l["heap"], bool) for l in lines), "memory heap flags are booleans",
          f"{[(l['name'], l['heap']) for l in lines]}")
    for l in lines:
        check(l["used"] <= l["high_water"], "memory used <= high_water", f"{l}")
        if not l["heap"]:
            check(l["high_water"] <= l["capacity"], "arena high_water <= capacity", f"{l}")
    check(rm.status == 200, "GET /metrics is 200", f"{rm.status}")
    samples = parse_metrics(rm.body.decode("utf-8"), "done")
    cross_check(samples, s1, s2, "done", exact=True)
    check(metric_mode(samples) == "done", "glossy_mission_mode{mode=\"done\"} is 1 at the end",
          metric_mode(samples))
    return s2, h, names


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("glossyd", help="path of the glossyd executable")
    ap.add_argument("--schema", default=os.path.join(REPO_ROOT, "docs", "status-api.schema.json"))
    ap.add_argument("--out", help="glossyd's output directory (default: a temporary one, removed "
                    "on success)")
    ap.add_argument("--keep-going", action="store_true",
                    help="do not stop at the first failed check: report every failed check at "
                    "the end (a failure that leaves nothing to check still stops the test)")
    args = ap.parse_args()
    global KEEP_GOING
    KEEP_GOING = args.keep_going

    def on_alarm(signum, frame):
        raise OverallTimeout()

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(OVERALL_TIMEOUT_S)
    t_start = time.monotonic()
    temp_out = None
    out = args.out
    if out is None:
        out = temp_out = tempfile.mkdtemp(prefix="glossy_status_api_")
    else:
        out = os.path.abspath(out)
        os.makedirs(out, exist_ok=True)
    child = None
    ok = False
    summary = []  # lines printed at the end, pass or fail
    try:
        with open(args.schema, encoding="utf-8") as f:
            schema = json.load(f)
        validators = Validators(schema)
        argv = [os.path.abspath(args.glossyd), "--hal", "sim", "--out", out,
                "--submaps", str(SUBMAPS), "--time-scale", f"{TIME_SCALE:g}",
                "--linger", str(LINGER_S), "--quiet", "--set", "web.port=0"]
        print("status_api_test: " + " ".join(argv), flush=True)
        child = GlossydChild(argv)
        port = child.wait_port(PORT_TIMEOUT_S, lambda m: CheckFailed("port line", m))
        print(f"status_api_test: glossyd (pid {child.proc.pid}) serves on {HOST}:{port}",
              flush=True)
        run = poll_while_running(port, validators)
        summary.append(f"polls while running: {run['polls']}; modes seen {run['modes']}; "
                       f"submaps reached {run['max_running_submaps']} before done; history == "
                       f"submaps exactly in {run['history_exact']} polls; version advanced in "
                       f"{run['advanced']} and elapsed_s in {run['elapsed_advanced']} running polls")
        check(child.proc.poll() is None, "glossyd lingers after the mission",
              f"exited with {child.proc.poll()}")
        final, history, mem_names = check_done(port, validators)
        m = final["mission"]
        summary.append(f"mission: {m['submaps']}/{m['target_submaps']} submaps, {m['scans']} "
                       f"scans, elapsed {m['elapsed_s']} s, end_reason {m['end_reason']}, deadline "
                       f"{m['deadline_s']} s, back end max {m['back_end_max_s']} s, overruns "
                       f"{m['deadline_overruns']}")
        summary.append(f"memory lines: {len(mem_names)} ({', '.join(mem_names)})")
        with soft():
            check_resources(port, schema)
        check_head(port)
        figures = check_errors(port)
        summary.append(f"oversized headers -> {figures['oversized_header']}; 12 KiB over 120 "
                       f"headers -> {figures['many_headers']}; 405 Allow: {figures['allow']!r}")
        summary.append(f"garbage request lines -> {figures['garbage']}")
        final2 = get_json(port, "/api/status", validators, "status", {"/api/status:ok": True})
        srv = final2["server"]
        summary.append(f"server: threads {srv['threads']}, requests {srv['requests']}, errors "
                       f"{srv['errors']}, not_ready {srv['not_ready']}, too_large "
                       f"{srv['too_large']}")
        check(child.proc.poll() is None, "glossyd still lingers after the checks",
              f"exited with {child.proc.poll()}")
        # SIGTERM during the linger ends glossyd at once with exit code 0.
        t0 = time.monotonic()
        child.proc.send_signal(signal.SIGTERM)
        try:
            rc = child.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            raise CheckFailed("SIGTERM ends glossyd", "still running 10 s after SIGTERM")
        summary.append(f"SIGTERM -> exit {rc} in {time.monotonic() - t0:.2f} s; total "
                       f"{time.monotonic() - t_start:.1f} s")
        check(rc == 0, "glossyd exits 0 on SIGTERM", f"exit code {rc}")
        check(os.path.exists(os.path.join(out, "metrics.json")), "mission outputs written",
              f"no metrics.json in {out}")
        summary.append(f"checks passed: {sum(PASSED.values())} ({len(PASSED)} kinds)")
        if FAILED:
            raise CheckFailed(next(iter(FAILED)), f"{len(FAILED)} kind(s) of check failed")
        ok = True
        print("status_api_test: PASS")
        for line in summary + [f"note: {n}" for n in NOTES]:
            print("  " + line)
        return 0
    except CheckFailed as e:
        for line in summary + [f"note: {n}" for n in NOTES]:
            print("  " + line)
        if FAILED:
            for name, (detail, n) in FAILED.items():
                print(f"status_api_test: FAIL {name} ({n}x; first: {detail})", file=sys.stderr)
        if not FAILED or e.check not in FAILED:
            print(f"status_api_test: FAIL {e.check}: {e.detail}", file=sys.stderr)
    except OverallTimeout:
        print(f"status_api_test: FAIL overall timeout: the test ran over {OVERALL_TIMEOUT_S} s",
              file=sys.stderr)
    except Exception as e:
        print(f"status_api_test: FAIL unexpected {type(e).__name__}: {e}", file=sys.stderr)
        import traceback
        traceback.print_exc()
    finally:
        signal.alarm(0)
        if child is not None:
            child.kill()  # a no-op once it exited
            if not ok:
                print(f"status_api_test: glossyd stderr (tail):\n{child.tail()}", file=sys.stderr)
                if child.proc.returncode is not None:
                    print(f"status_api_test: glossyd exit code {child.proc.returncode}",
                          file=sys.stderr)
        if temp_out is not None:
            if ok:
                shutil.rmtree(temp_out, ignore_errors=True)
            else:
                print(f"status_api_test: outputs kept in {temp_out}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
