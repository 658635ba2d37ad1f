#!/usr/bin/env python3
"""posefair-server under abuse, as a real process on loopback (the abuse issue's attacks).

For each attack (tests/server/h2_abuse.py, from 127.0.0.2): during it and after it a good Smooth
from another client (the posefair CLI, from 127.0.0.1, with a 2 s deadline) succeeds, and the
server's resident size stays under its memory quota. A server that must stop (its listener
dead, or its size past --max_rss_mb) exits 75 and a supervisor here restarts it, as Kubernetes
would. Also: finite but extreme values give a precise INVALID_ARGUMENT in batch, chunked and
stream calls, never OK with NaN.

Usage: abuse_test.py SOURCE_DIR SERVER CLI
"""
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

SOURCE = SERVER = CLI = None
QUOTA_MB = 256


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def resident_mb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


class Supervised:
    """posefair-server on a free loopback port, restarted when it exits 75 (at most 30 times).

    A sampler thread records the largest resident size of whichever process is running."""

    def __init__(self, *flags, prefix=()):
        self.port = free_port()
        self.args = list(prefix) + [SERVER, f"--listen=127.0.0.1:{self.port}",
                                    "--listener_check_seconds=0.25", "--grace_seconds=1",
                                    f"--memory_quota_mb={QUOTA_MB}"] + list(flags)
        self.log = tempfile.NamedTemporaryFile(prefix="posefair-abuse-", suffix=".log", delete=False)
        self.exits, self.max_rss_mb = [], 0.0
        self.proc = None
        self.stopping = False
        self.lock = threading.Lock()
        self._start()
        self.watcher = threading.Thread(target=self._watch, daemon=True)
        self.watcher.start()
        self.sampler = threading.Thread(target=self._sample, daemon=True)
        self.sampler.start()
        wait_until(lambda: self.healthy(), 10)

    def _start(self):
        self.proc = subprocess.Popen(self.args, stdout=self.log, stderr=subprocess.STDOUT)

    def _watch(self):
        while not self.stopping:
            code = self.proc.wait()
            with self.lock:
                if self.stopping:
                    return
                self.exits.append(code)
                if code != 75 or len(self.exits) > 30:
                    return
                self._start()

    def _sample(self):
        while not self.stopping:
            self.max_rss_mb = max(self.max_rss_mb, resident_mb(self.proc.pid))
            time.sleep(0.05)

    def healthy(self):
        r = subprocess.run([CLI, "health", "--server", f"127.0.0.1:{self.port}"],
                           capture_output=True, text=True, timeout=10)
        return r.returncode == 0

    def output(self):
        with open(self.log.name, errors="replace") as f:
            return f.read()

    def stop(self):
        with self.lock:
            self.stopping = True
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        os.unlink(self.log.name)


def wait_until(predicate, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def good_smooth(port):
    """The bundled file smoothed through the server with a 2 s deadline: (ok, seconds, stderr)."""
    start = time.monotonic()
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([CLI, "smooth", os.path.join(SOURCE, "data/freiburg1_xyz-groundtruth.txt"),
                            "--server", f"127.0.0.1:{port}", "--timeout", "2",
                            "--position-cutoff", "4", "--orientation-cutoff", "4",
                            "-o", os.path.join(d, "out.txt")], capture_output=True, text=True,
                           timeout=30)
    return r.returncode == 0, time.monotonic() - start, r.stderr


def attack(mode, port, *args):
    return subprocess.Popen([sys.executable, os.path.join(SOURCE, "tests/server/h2_abuse.py"), mode,
                             "127.0.0.1", str(port), "--source", "127.0.0.2"] + list(args),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


class AbuseTest(unittest.TestCase):
    def check_served_during(self, server, attacker, checks=3, spacing=1.0):
        """Good calls while the attack runs and once it is over; each within 2 s."""
        time.sleep(0.5)
        for _ in range(checks):
            ok, seconds, err = good_smooth(server.port)
            self.assertTrue(ok, f"a good Smooth failed during the attack: {err}\n{server.output()[-2000:]}")
            self.assertLess(seconds, 2.5, err)
            time.sleep(spacing)
        out, _ = attacker.communicate(timeout=90)
        print(out.strip(), flush=True)
        time.sleep(0.5)
        ok, seconds, err = good_smooth(server.port)
        self.assertTrue(ok, f"a good Smooth failed after the attack: {err}")
        self.assertLess(server.max_rss_mb, QUOTA_MB,
                        f"resident size {server.max_rss_mb:.0f} MB over the {QUOTA_MB} MB quota")
        print(f"largest resident size {server.max_rss_mb:.0f} MB; exits {server.exits}", flush=True)

    def test_idle_chunked_calls_lock_no_one_out(self):
        server = Supervised("--stream_idle_timeout_seconds=2")
        try:
            attacker = attack("idle-calls", server.port, "--count", "65", "--seconds", "5")
            self.check_served_during(server, attacker)
            log = server.output()
            self.assertIn("per address (--max_calls_per_peer)", log)
            self.assertIn("DEADLINE_EXCEEDED: no chunk for 2 s", log)
        finally:
            server.stop()

    def test_rapid_reset(self):
        """gRPC 1.51 keeps ~17 KB of every reset stream for good (docs/operations.md), so the
        server bounds its size by draining and restarting at --max_rss_mb. Calls that meet a
        restart can fail; the test counts them, needs most to succeed, and every call after
        the attack. (Some runs the streams are freed and no restart is needed.) What bounds a
        flood per connection is a front proxy."""
        server = Supervised("--max_rss_mb=160")
        try:
            attacker = attack("rapid-reset", server.port, "--seconds", "8")
            time.sleep(0.5)
            results = []
            while attacker.poll() is None:
                ok, seconds, _ = good_smooth(server.port)
                results.append(ok and seconds < 2.5)
            print(attacker.stdout.read().strip(), flush=True)
            print(f"good calls during the flood: {sum(results)} of {len(results)} within 2 s; "
                  f"restarts {len(server.exits)}; largest resident size {server.max_rss_mb:.0f} MB",
                  flush=True)
            self.assertGreaterEqual(sum(results), len(results) / 2, results)
            self.assertLess(server.max_rss_mb, QUOTA_MB)
            self.assertTrue(wait_until(server.healthy, 10), server.output()[-2000:])
            for _ in range(3):
                ok, seconds, err = good_smooth(server.port)
                self.assertTrue(ok and seconds < 2.5, err)
        finally:
            server.stop()

    def test_continuation_flood(self):
        server = Supervised()
        try:
            attacker = attack("continuation", server.port, "--seconds", "5")
            self.check_served_during(server, attacker)
            self.assertEqual(server.exits, [])
        finally:
            server.stop()

    def test_fd_exhaustion_recovers(self):
        server = Supervised(prefix=("prlimit", "--nofile=256:256"))
        try:
            attacker = attack("connections", server.port, "--count", "400", "--seconds", "3")
            out, _ = attacker.communicate(timeout=60)
            print(out.strip(), flush=True)
            served = wait_until(lambda: good_smooth(server.port)[0], 20)
            log = server.output()
            self.assertTrue(served, log[-3000:])
            if "Too many open files" in log:  # gRPC's acceptor died: the watchdog restarted it
                self.assertIn("unhealthy: the listener", log)
                self.assertIn(75, server.exits)
            ok, seconds, err = good_smooth(server.port)
            self.assertTrue(ok and seconds < 2.5, err)
        finally:
            server.stop()


class ExtremeValuesTest(unittest.TestCase):
    """Finite but extreme values through the real server: batch, chunked and stream."""

    @classmethod
    def setUpClass(cls):
        cls.server = Supervised()
        cls.dir = tempfile.TemporaryDirectory()

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()
        cls.dir.cleanup()

    def write(self, name, frames, huge_at=None):
        path = os.path.join(self.dir.name, name)
        with open(path, "w") as f:
            for k in range(frames):
                t = 0.01 * k
                x = "1.7e308" if k == huge_at else repr(math.sin(t))
                f.write(f"{t:.2f} {x} {math.cos(t)} 0.5 0 0 0 1\n")
        return path

    def cli(self, *args):
        r = subprocess.run([CLI] + list(args) + ["--server", f"127.0.0.1:{self.server.port}",
                                                 "-o", os.path.join(self.dir.name, "out.txt")],
                           capture_output=True, text=True, timeout=120)
        return r.returncode, r.stderr

    def test_batch(self):
        code, err = self.cli("smooth", self.write("huge.txt", 500, huge_at=17))
        self.assertEqual(code, 1, err)
        self.assertIn("INVALID_ARGUMENT", err)
        self.assertIn("frame 17, field position", err)
        normal = self.write("normal.txt", 500)
        for flags, option in [(["--alpha", "1e100", "--beta", "1e100"], "option alpha"),
                              (["--position-cutoff", "1e-8"], "option position_cutoff_hz"),
                              (["--position-cutoff", "0.001"], "the lowest cutoff here is")]:
            code, err = self.cli("smooth", normal, *flags)
            self.assertEqual(code, 1, err)
            self.assertIn("INVALID_ARGUMENT", err)
            self.assertIn(option, err)
            self.assertNotIn("nan", err.lower().replace("nyquist", ""))

    def test_chunked(self):
        # 80000 frames are over 4 MiB: the client sends them through SmoothChunked.
        code, err = self.cli("smooth", self.write("huge-long.txt", 80000, huge_at=70001),
                             "--position-cutoff", "4", "--orientation-cutoff", "4")
        self.assertEqual(code, 1, err)
        self.assertIn("INVALID_ARGUMENT", err)
        self.assertIn("frame 70001, field position", err)

    def test_stream(self):
        path = self.write("huge-stream.txt", 300, huge_at=50)
        code, err = self.cli("stream", path)
        self.assertEqual(code, 1, err)
        self.assertIn("INVALID_ARGUMENT", err)
        self.assertIn("frame 50", err)
        code, err = self.cli("stream", path, "--invalid-as-missing")
        self.assertEqual(code, 0, err)
        with open(os.path.join(self.dir.name, "out.txt")) as f:
            values = [float(v) for line in f for v in line.split()[1:]]
        self.assertEqual(len(values), 300 * 7)
        self.assertTrue(all(math.isfinite(v) for v in values))


if __name__ == "__main__":
    SOURCE, SERVER, CLI = sys.argv[1:4]
    del sys.argv[1:4]
    unittest.main(verbosity=2)
