#!/usr/bin/env bash
# cmake --install the build tree into a scratch prefix, then configure, build and run a tiny
# consumer project against it (find_package(posefair CONFIG), posefair::core and ::client).
# Usage: install_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
test -x "$work/prefix/bin/posefair-server" && test -x "$work/prefix/bin/posefair"
test -f "$work/prefix/include/core/batch/smoother.h"
test -f "$work/prefix/include/posefair/v1/posefair.pb.h"
cmake -S "$src/tests/install/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_BUILD_TYPE=Release > "$work/configure.log"
cmake --build "$work/consumer" -j2 > "$work/build.log" || { cat "$work/build.log"; exit 1; }
"$work/consumer/consumer"

# The Python package as scripts/install-python.sh installs it: Debian's python3 imports it from
# the prefix and its local() finds the installed server on PATH.
site=$(find "$work/prefix/lib" -maxdepth 3 -name dist-packages -type d | head -1)
test -f "$work/prefix/share/posefair/posefair_blender.zip"
PATH="$work/prefix/bin:$PATH" PYTHONPATH="$site" POSEFAIR_SERVER= /usr/bin/python3 -c '
import os, numpy as np, posefair
assert posefair.__file__.startswith(os.environ["PYTHONPATH"]), posefair.__file__
with posefair.local() as client:
    assert client.local_server.binary.endswith("/prefix/bin/posefair-server"), client.local_server.binary
    r = client.smooth(np.arange(100) / 100, position=np.zeros((100, 3)))
    assert r.position.shape == (100, 3)
print("installed Python package: ok")'
