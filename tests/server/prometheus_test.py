#!/usr/bin/env python3
"""posefair-server's metrics as a real Prometheus scrapes them.

Starts posefair-server with --metrics_listen and Debian's prometheus (2.42) scraping it every
second, both on loopback; sends a Smooth, a SmoothChunked (a 60000-frame file), a SmoothStream
and a bad request through the posefair CLI; then reads the counters and histograms back
through Prometheus' HTTP API and checks their values; `promtool check metrics` lints the
exposition's names. Usage:
prometheus_test.py POSEFAIR_SERVER POSEFAIR_CLI DATA_FILE. Exit 77 (skipped) when the
prometheus binary is not installed (apt-get install prometheus).
"""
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
import urllib.parse
import urllib.request

SERVER, CLI, DATA = sys.argv[1], sys.argv[2], sys.argv[3]
PROMETHEUS = shutil.which("prometheus")
if PROMETHEUS is None:
    print("prometheus is not installed (apt-get install prometheus): skipped")
    sys.exit(77)

failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server():
    """posefair-server on free ports; returns (process, grpc port, metrics port)."""
    proc = subprocess.Popen([SERVER, "--listen=127.0.0.1:0", "--metrics_listen=127.0.0.1:0"],
                            stderr=subprocess.PIPE, text=True)
    grpc_port = metrics_port = None
    while grpc_port is None:
        line = proc.stderr.readline()
        if not line:
            raise RuntimeError("posefair-server exited before listening")
        m = re.search(r"metrics at http://127\.0\.0\.1:(\d+)/metrics", line)
        if m:
            metrics_port = int(m.group(1))
        m = re.search(r"\(port (\d+)\)", line)
        if m:
            grpc_port = int(m.group(1))
    return proc, grpc_port, metrics_port


def query(api, expr):
    """The instant vector of `expr` as {frozenset(labels): value}."""
    url = f"{api}/api/v1/query?" + urllib.parse.urlencode({"query": expr})
    with urllib.request.urlopen(url, timeout=5) as r:
        body = json.load(r)
    out = {}
    for sample in body["data"]["result"]:
        labels = {k: v for k, v in sample["metric"].items()
                  if k not in ("__name__", "instance", "job")}
        out[frozenset(labels.items())] = float(sample["value"][1])
    return out


def value(result, **labels):
    return result.get(frozenset(labels.items()))


def write_long_file(path, frames):
    with open(path, "w") as f:
        for k in range(frames):
            t = k * 0.001
            f.write(f"{t:.3f} {math.sin(t):.6f} {math.cos(t):.6f} 1.0 0 0 "
                    f"{math.sin(0.1 * t):.6f} {math.cos(0.1 * t):.6f}\n")


def main():
    work = tempfile.mkdtemp(prefix="posefair_prometheus_")
    server, grpc_port, metrics_port = start_server()
    prom_port = free_port()
    config = os.path.join(work, "prometheus.yml")
    with open(config, "w") as f:
        f.write("global: {scrape_interval: 1s, evaluation_interval: 1s}\n"
                "scrape_configs:\n"
                "  - job_name: posefair\n"
                f"    static_configs: [{{targets: ['127.0.0.1:{metrics_port}']}}]\n")
    prom = subprocess.Popen([PROMETHEUS, f"--config.file={config}",
                             f"--storage.tsdb.path={work}/tsdb",
                             f"--web.listen-address=127.0.0.1:{prom_port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    api = f"http://127.0.0.1:{prom_port}"
    try:
        for _ in range(100):
            try:
                with urllib.request.urlopen(f"{api}/-/ready", timeout=1) as r:
                    if r.status == 200:
                        break
            except OSError:
                time.sleep(0.2)
        target = f"127.0.0.1:{grpc_port}"
        out = os.path.join(work, "out.txt")
        long_file = os.path.join(work, "long.txt")
        write_long_file(long_file, 60000)
        calls = [("Smooth", [CLI, "smooth", DATA, "--server", target, "-o", out], 0),
                 ("SmoothChunked", [CLI, "smooth", long_file, "--server", target, "-o", out,
                                    "--position-cutoff", "5", "--orientation-cutoff", "5"], 0),
                 ("SmoothStream", [CLI, "stream", DATA, "--server", target, "-o", out], 0),
                 ("bad Smooth", [CLI, "smooth", DATA, "--server", target, "-o", out,
                                 "--position-cutoff", "1000"], 1)]
        for name, command, code in calls:
            r = subprocess.run(command, stderr=subprocess.PIPE, text=True)
            check(r.returncode == code, f"{name} call exits {code} (got {r.returncode}: "
                                        f"{r.stderr.strip()[-200:]})")
        # Scraped every second: wait until the last call shows.
        requests = {}
        for _ in range(60):
            requests = query(api, "posefair_requests_total")
            if value(requests, rpc="Smooth", code="INVALID_ARGUMENT") == 1:
                break
            time.sleep(0.5)
        check(value(requests, rpc="Smooth", code="OK") == 1, f"Smooth OK 1: {requests}")
        check(value(requests, rpc="Smooth", code="INVALID_ARGUMENT") == 1,
              "Smooth INVALID_ARGUMENT 1")
        check(value(requests, rpc="SmoothChunked", code="OK") == 1, "SmoothChunked OK 1")
        check(value(requests, rpc="SmoothStream", code="OK") == 1, "SmoothStream OK 1")
        frames = query(api, "posefair_frames_total")
        check(value(frames, rpc="SmoothChunked", direction="in") == 60000,
              f"SmoothChunked frames in 60000: {frames}")
        check(value(frames, rpc="SmoothChunked", direction="out") == 60000,
              "SmoothChunked frames out 60000")
        check(value(frames, rpc="SmoothStream", direction="in") == 3000, "stream frames in 3000")
        check(value(frames, rpc="SmoothStream", direction="out") == 3000, "stream frames out 3000")
        check(value(frames, rpc="Smooth", direction="in") == 6000, "Smooth frames in 2 x 3000")
        check(value(frames, rpc="Smooth", direction="out") == 3000, "Smooth frames out 3000")
        durations = query(api, "posefair_request_duration_seconds_count")
        check(value(durations, rpc="Smooth") == 2, f"Smooth duration count 2: {durations}")
        buckets = query(api, 'posefair_request_duration_seconds_bucket{rpc="SmoothChunked"}')
        check(value(buckets, rpc="SmoothChunked", le="+Inf") == 1, "SmoothChunked +Inf bucket 1")
        p99 = query(api, "histogram_quantile(0.99, sum by (le) "
                         "(posefair_request_duration_seconds_bucket{rpc=\"Smooth\"}))")
        check(len(p99) == 1 and 0 < list(p99.values())[0] < 60, f"Smooth p99 {p99}")
        solves = query(api, "posefair_solve_seconds_count")
        check(value(solves, curve="position") == 2 and value(solves, curve="orientation") == 2,
              f"two batch solves per curve: {solves}")
        lag = query(api, "posefair_stream_lag_seconds_count")
        check(value(lag) is not None and value(lag) > 0, f"stream lag observed: {lag}")
        check(value(query(api, 'up{job="posefair"}')) == 1, "the target is up")
        check(value(query(api, "posefair_active_streams")) == 0, "no stream open now")
        check(value(query(api, "posefair_draining")) == 0, "not draining")
        rss = query(api, "process_resident_memory_bytes")
        check(value(rss) is not None and value(rss) > 1e6, f"process RSS {rss}")
        # Prometheus' own lint of names, units and suffixes on the exposition as served.
        with urllib.request.urlopen(f"http://127.0.0.1:{metrics_port}/metrics", timeout=5) as r:
            exposition = r.read()
        lint = subprocess.run([shutil.which("promtool") or "promtool", "check", "metrics"],
                              input=exposition, capture_output=True)
        check(lint.returncode == 0 and not lint.stdout.strip(),
              f"promtool check metrics: {(lint.stdout + lint.stderr).decode().strip()}")
    finally:
        for p in (prom, server):
            p.send_signal(signal.SIGTERM)
        for p in (prom, server):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        shutil.rmtree(work, ignore_errors=True)
    if failures:
        print(f"{len(failures)} check(s) failed")
        sys.exit(1)
    print("all checks passed")


main()
