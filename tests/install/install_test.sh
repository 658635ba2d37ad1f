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
