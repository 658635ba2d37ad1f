#!/usr/bin/env python3
"""The layering rule of core/ (docs/design.md), checked from the includes.

Rules:
  - core/numerics includes nothing of core/batch or core/live; core/batch nothing of core/live.
  - core/ includes no gRPC, protobuf, generated proto code, server/ or client/.
  - server/ and client/ include only core's public headers (none under an internal/ folder).
The test runs the checker on the tree, and on small trees that break each rule, where it must
report the violation: a checker that cannot fail would prove nothing.

Usage: layering_test.py SOURCE_DIR
"""
import os
import re
import sys
import tempfile
import unittest

INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')

# (folder whose files are checked, pattern an include must not match, the rule's words)
RULES = [
    ("core/numerics", re.compile(r"^core/(batch|live)/"), "numerics must not include batch or live"),
    ("core/batch", re.compile(r"^core/live/"), "batch must not include live"),
    ("core", re.compile(r"^(grpc|grpcpp|google/protobuf)/|^proto/|^posefair/v1/|^server/|^client/"),
     "core must not include gRPC, protobuf, proto, server/ or client/"),
    ("server", re.compile(r"^core/.*/internal/"), "server/ includes core's public headers only"),
    ("client", re.compile(r"^core/.*/internal/"), "client/ includes core's public headers only"),
]
SOURCE = (".h", ".cc", ".hpp", ".cpp")


def violations(root):
    """Every (file:line, include, rule) in `root` that breaks a rule."""
    found = []
    for folder, forbidden, rule in RULES:
        top = os.path.join(root, folder)
        for dirpath, _, names in os.walk(top):
            for name in sorted(names):
                if not name.endswith(SOURCE):
                    continue
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8", errors="replace") as f:
                    for number, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if m and forbidden.search(m.group(1)):
                            where = f"{os.path.relpath(path, root)}:{number}"
                            found.append((where, m.group(1), rule))
    return found


def write(root, path, text):
    full = os.path.join(root, path)
    os.makedirs(os.path.dirname(full), exist_ok=True)
    with open(full, "w", encoding="utf-8") as f:
        f.write(text)


class LayeringTest(unittest.TestCase):
    source_dir = "."

    def test_the_tree_keeps_the_rule(self):
        found = violations(self.source_dir)
        self.assertEqual(found, [], "\n".join(f"{w}: includes {i}: {r}" for w, i, r in found))

    def test_each_rule_is_enforced(self):
        cases = [
            ("core/numerics/internal/x.h", '#include "core/batch/options.h"\n'),
            ("core/numerics/y.cc", '#include "core/live/stream_smoother.h"\n'),
            ("core/batch/internal/z.cc", '  #include "core/live/fixed_lag_smoother.h"\n'),
            ("core/live/w.cc", "#include <grpcpp/grpcpp.h>\n"),
            ("core/batch/v.cc", '#include "proto/posefair/v1/posefair.pb.h"\n'),
            ("server/u.cc", '#include "core/batch/internal/validation.h"\n'),
            ("client/t.cc", '#include "core/numerics/internal/timeline.h"\n'),
        ]
        for path, text in cases:
            with self.subTest(path=path), tempfile.TemporaryDirectory() as root:
                write(root, path, '#include <vector>\n' + text)
                found = violations(root)
                self.assertEqual(len(found), 1, found)
                self.assertEqual(found[0][0], f"{path}:2")

    def test_allowed_includes_pass(self):
        with tempfile.TemporaryDirectory() as root:
            write(root, "core/live/a.cc", '#include "core/batch/internal/curve_fairing.h"\n')
            write(root, "core/batch/b.cc", '#include "core/numerics/internal/banded.h"\n')
            write(root, "server/c.cc", '#include "core/live/fixed_lag_smoother.h"\n')
            self.assertEqual(violations(root), [])


if __name__ == "__main__":
    if len(sys.argv) > 1:
        LayeringTest.source_dir = sys.argv.pop(1)
    unittest.main(verbosity=2)
