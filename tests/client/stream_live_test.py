"""posefair stream on a live input: a tracker writing its file into a pipe as it captures.

  stream_live_test.py POSEFAIR_CLI SOURCE_DIR POSEFAIR_SERVER

Each line is sent once it is whole and each frame written once it is back, so frames come out
a lag after they went in, while the input is still being written; the output is byte for byte
the replay of the same file, and a bad line ends the stream with its line named and no -o file.
A tracker silent for longer than the server's idle limit gets a new stream when it goes on.
"""
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

CLI, SOURCE, SERVER = sys.argv[1], sys.argv[2], sys.argv[3]
DATA = os.path.join(SOURCE, "data", "freiburg1_xyz-groundtruth.txt")


class StreamLiveTest(unittest.TestCase):
    def setUp(self):
        self.work = tempfile.mkdtemp(prefix="posefair_live_")
        with open(DATA) as f:
            self.lines = f.readlines()[:403]  # 3 comment lines and 400 frames at ~100 Hz

    def tearDown(self):
        shutil.rmtree(self.work)

    def feed(self, args, lines, pause, silent_after=None, silence=0):
        """Runs the CLI on a pipe fed a line every `pause` s (and `silence` s after line
        `silent_after`); (sent, out, ended, code, stderr): the times each line was written and
        each output line read, when the last went in, the exit code."""
        process = subprocess.Popen([CLI, "stream", "-", *args], stdin=subprocess.PIPE,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        out = []

        def read():
            for line in process.stdout:
                out.append((time.monotonic(), line))

        reader = threading.Thread(target=read)
        reader.start()
        sent = []
        for line in lines:
            process.stdin.write(line.encode())
            process.stdin.flush()
            sent.append(time.monotonic())
            time.sleep(silence if len(sent) - 1 == silent_after else pause)
        ended = time.monotonic()
        time.sleep(0.3)
        process.stdin.close()
        reader.join(60)
        code = process.wait(60)
        return sent, out, ended, code, process.stderr.read().decode()

    def test_frames_come_out_a_lag_after_they_go_in(self):
        sent, out, ended, code, said = self.feed(["--lag", "0.05"], self.lines, 0.01)
        self.assertEqual(code, 0, said)
        self.assertEqual(len(out), len(self.lines))
        # Frames come back while the input is still written, the lag (5 frames here) after
        # they went in: 390 of the 400 before the last line went in, in well under a second.
        before_end = sum(1 for t, _ in out if t < ended)
        self.assertGreaterEqual(before_end, 390, said)
        delays = sorted(t - s for (t, _), s in zip(out, sent))
        self.assertLess(delays[len(delays) // 2], 0.5, delays)
        replay = os.path.join(self.work, "replay.txt")
        source = os.path.join(self.work, "take.txt")
        with open(source, "w") as f:
            f.writelines(self.lines)
        subprocess.run([CLI, "stream", source, "--lag", "0.05", "-o", replay], check=True,
                       stderr=subprocess.DEVNULL)
        with open(replay, "rb") as f:
            self.assertEqual(b"".join(line for _, line in out), f.read())
        self.assertIn("stdin: 400 frames streamed (fixed-lag)", said)

    def test_a_bad_line_names_its_line_and_writes_no_file(self):
        lines = list(self.lines[:200])
        lines[150] = lines[150].replace(" ", " x", 1)  # line 151: its tx is not a number
        target = os.path.join(self.work, "out.txt")
        _, out, _, code, said = self.feed(["-o", target], lines, 0)
        self.assertEqual(code, 1, said)
        self.assertIn("line 151: column tx", said)
        self.assertEqual(os.listdir(self.work), [])  # neither out.txt nor its partial file


    def test_a_tracker_silent_past_the_idle_limit_gets_a_new_stream(self):
        with socket.socket() as s:  # a port nothing listens on yet
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        server = subprocess.Popen([SERVER, f"--listen=127.0.0.1:{port}",
                                   "--stream_idle_timeout_seconds=1"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            address = ["--server", f"127.0.0.1:{port}"]
            for _ in range(50):  # until it serves
                if subprocess.run([CLI, "health", *address], capture_output=True).returncode == 0:
                    break
                time.sleep(0.1)
            # Silent for 2.5 s after frame 200 (line 203), then on to the end; and silent at the
            # end before the input closes.
            _, out, _, code, said = self.feed(address, self.lines, 0, 202, 2.5)
            self.assertEqual(code, 0, said)
            self.assertEqual(len(out), len(self.lines))
            self.assertIn("DEADLINE_EXCEEDED after", said)
            self.assertIn("stdin: 400 frames streamed", said)
            _, out, _, code, said = self.feed(address, self.lines, 0, len(self.lines) - 1, 2.5)
            self.assertEqual(code, 0, said)
            self.assertEqual(len(out), len(self.lines))
        finally:
            server.terminate()
            server.wait(30)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
