"""The Python package's round trip against the C++ client's, on the same data and server.

  PYTHONPATH=build/python /usr/bin/python3 bench/python_client_bench.py \
      build/server/posefair-server build/tests/python/cpp_client_roundtrip

For 1e4 and 1e5 frames (both curves, named cutoffs: the cheapest solve, so the clients' own
costs weigh most): the median seconds of Client.smooth (numpy arrays in, numpy arrays out) and
of posefair::Client::Smooth (protos in, protos out), in alternating rounds against one
posefair-server, and their ratio. Target: at most 1.5x.
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import posefair
from posefair import _local, _options
from posefair.v1 import posefair_pb2 as pb

TARGET_RATIO = 1.5
ROUNDS = 4


def data(n):
    rng = np.random.default_rng(n)
    t = np.arange(n) / 1000.0
    p = np.c_[np.sin(t), np.cos(t), t] + rng.normal(0, 0.002, (n, 3))
    angle = 0.5 * np.sin(t)
    q = np.c_[np.cos(angle / 2), np.zeros(n), np.sin(angle / 2), np.zeros(n)]
    return t, p, q


def cpp_seconds(tool, target, request_path, repeat):
    with tempfile.NamedTemporaryFile(suffix=".pb") as out:
        done = subprocess.run([tool, "--target", target, "--request", request_path,
                               "--response", out.name, "--repeat", str(repeat)],
                              capture_output=True, text=True, check=True)
    return json.loads(done.stdout)["median_seconds"]


def python_seconds(client, t, p, q, options, repeat):
    seconds = []
    for _ in range(repeat):
        start = time.perf_counter()
        client.smooth(t, position=p, orientation=q, **options)
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds)


def main():
    server_binary, tool = sys.argv[1:3]
    options = {"position_cutoff_hz": 6.0, "orientation_cutoff_hz": 6.0}
    server = _local.LocalServer(server_binary).start()
    rows, ok = [], True
    try:
        with posefair.connect(server.target) as client, tempfile.TemporaryDirectory() as work:
            for n, repeat in ((10_000, 21), (100_000, 7)):
                t, p, q = data(n)
                request = pb.SmoothRequest(options=_options.smoothing_options(options))
                track = request.tracks.add(name="track", time=t)
                track.position.extend(p.ravel())
                track.orientation.extend(q.ravel())
                path = os.path.join(work, f"request-{n}.pb")
                with open(path, "wb") as f:
                    f.write(request.SerializeToString())
                python_seconds(client, t, p, q, options, 2)  # warm: channel, server heap
                cpp, py = [], []
                for _ in range(ROUNDS):
                    cpp.append(cpp_seconds(tool, server.target, path, repeat))
                    py.append(python_seconds(client, t, p, q, options, repeat))
                c, y = statistics.median(cpp), statistics.median(py)
                rows.append((n, c, y, y / c))
                ok &= y / c <= TARGET_RATIO
    finally:
        server.stop()
    print("Python package round trip vs the C++ client (same server, same data, medians)")
    print(f"{'frames':>8} {'C++ ms':>9} {'Python ms':>10} {'ratio':>7}  target <= {TARGET_RATIO}x")
    for n, c, y, r in rows:
        print(f"{n:>8} {c * 1e3:>9.2f} {y * 1e3:>10.2f} {r:>6.2f}x  {'met' if r <= TARGET_RATIO else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
