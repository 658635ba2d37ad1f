"""posefair smooth's progress on a terminal: run under a pseudo-terminal, as a user sees it.

  batch_progress_tty_test.py POSEFAIR_CLI SOURCE_DIR

A folder run redraws one status line (carriage return, erase line) with a bar, files and frames
done, the rate and the time left, prints a failure above it, and ends with the table; a single
long file shows its phase on the status line, which is erased before the summary. Off a
terminal (batch_cli_test.cc) neither status line appears.
"""
import os
import pty
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

CLI, SOURCE = sys.argv[1], sys.argv[2]
DATA = os.path.join(SOURCE, "data", "freiburg1_xyz-groundtruth.txt")
STATUS = "\r\x1b[K"


def on_terminal(*args):
    """The CLI's stderr as a terminal shows it (bytes as text), and its exit code."""
    master, slave = pty.openpty()
    process = subprocess.Popen([CLI, *args], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=slave, env={**os.environ, "TERM": "xterm"})
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return b"".join(chunks).decode(), process.wait(60)


class ProgressOnATerminal(unittest.TestCase):

    def setUp(self):
        self.work = tempfile.mkdtemp()
        self.inputs = os.path.join(self.work, "in")
        os.makedirs(self.inputs)

    def tearDown(self):
        shutil.rmtree(self.work)

    def test_a_folder_shows_a_redrawn_bar_and_the_table(self):
        for i in range(6):
            shutil.copy(DATA, os.path.join(self.inputs, f"take{i}.txt"))
        with open(os.path.join(self.inputs, "bad.txt"), "w") as f:
            f.write("1 2 3\n")
        shown, code = on_terminal("smooth", self.inputs, "-o", os.path.join(self.work, "out"),
                                  "--jobs", "1")
        self.assertEqual(code, 1, shown)
        bars = re.findall(r"\r\x1b\[K\[([#.]{24})\] (\d+)/7 files, ([0-9.]+ k?)frames, "
                          r"[0-9.]+ k?frames/s", shown)
        self.assertGreaterEqual(len(bars), 2, shown)
        self.assertEqual(bars[0][1], "0")
        self.assertIn(", 0:0", shown)  # time left
        self.assertRegex(shown, r"\r\x1b\[K\[\d/7\] bad.txt: FAILED: .*found 3\r\n")
        table = shown[shown.index("file "):]
        self.assertIn("6 of 7 files smoothed", table)
        self.assertNotIn(STATUS, table.split("\n", 1)[1])  # the bar is gone when the table comes
        for i in range(6):
            self.assertRegex(table, rf"take{i}.txt +3000 ")
        # Off the terminal the same run says one line per file instead (batch_cli_test.cc).

    def test_a_single_file_shows_its_phase_then_the_summary(self):
        big = os.path.join(self.inputs, "long.txt")
        with open(DATA) as f:
            rows = [line.split() for line in f if not line.startswith("#")]
        with open(big, "w") as f:  # 60 copies end to end: 180 000 frames, a few seconds
            t0, step = float(rows[0][0]), float(rows[1][0]) - float(rows[0][0])
            for k in range(60):
                for j, row in enumerate(rows):
                    f.write(f"{t0 + (k * len(rows) + j) * step:.6f} {' '.join(row[1:])}\n")
        shown, code = on_terminal("smooth", big, "-o", os.path.join(self.work, "long-out.txt"))
        self.assertEqual(code, 0, shown)
        phases = re.findall(r"\r\x1b\[Kposefair: long.txt: (\w*) \([0-9.]+ s\)", shown)
        self.assertTrue(phases, shown)
        self.assertTrue(set(phases) <= {"", "reading", "solving", "writing"}, phases)
        self.assertIn("solving", phases, shown)
        summary = shown[shown.index("long.txt: 180000 frames"):]
        self.assertNotIn(STATUS, summary)  # the status line was erased before the summary
        self.assertIn("  orientation: cutoff", summary)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
