"""examples/python/ run as a user runs them, on the bundled trajectory, each with its own local
server (POSEFAIR_SERVER names the built one)."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
EXAMPLES = os.path.join(ROOT, "examples", "python")
DATA = os.path.join(ROOT, "data", "freiburg1_xyz-groundtruth.txt")


def run(script, *args, cwd=None):
    return subprocess.run([sys.executable, os.path.join(EXAMPLES, script), *args],
                          capture_output=True, text=True, timeout=120, cwd=cwd)


class ExamplesTest(unittest.TestCase):

    def setUp(self):
        self.work = tempfile.mkdtemp()

    def tearDown(self):
        shutil.rmtree(self.work)

    def test_smooth_file_keeps_every_frame(self):
        out = os.path.join(self.work, "out.txt")
        done = run("smooth_file.py", DATA, out)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertRegex(done.stdout, r"3000 frames; position [0-9.]+ Hz \(WEIGHT_CHOICE_AUTOMATIC\)")
        before, after = np.loadtxt(DATA, ndmin=2), np.loadtxt(out, ndmin=2)
        self.assertEqual(after.shape, before.shape)
        np.testing.assert_allclose(after[:, 0], before[:, 0], rtol=0, atol=1e-6)
        self.assertLess(np.abs(after[:, 1:4] - before[:, 1:4]).max(), 0.01)

    def test_live_stream_gets_every_frame_back(self):
        done = run("live_stream.py", "--seconds", "0.6")
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertRegex(done.stdout, r"\b60 frames back of 60 sent")

    def test_folder_goes_on_past_a_bad_file(self):
        source = os.path.join(self.work, "in")
        os.makedirs(source)
        shutil.copy(DATA, os.path.join(source, "a.txt"))
        with open(DATA) as f, open(os.path.join(source, "b.txt"), "w") as g:
            g.writelines(f.readlines()[:400])
        with open(os.path.join(source, "bad.txt"), "w") as g:
            g.write("1 2 3\n")
        target = os.path.join(self.work, "out")
        done = run("smooth_folder.py", source, target, "--jobs", "2")
        self.assertEqual(done.returncode, 1, done.stderr)
        self.assertIn("2 of 3 files smoothed", done.stdout)
        self.assertRegex(done.stderr, r"bad.txt: .*3 columns")
        self.assertEqual(sorted(os.listdir(target)), ["a.txt", "b.txt"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
