#!/usr/bin/env bash
# The main job: set up, build, and smooth the bundled real trajectory with `posefair smooth`
# in the default mode, with a before/after plot (the service runs in-process; the same command
# takes --server HOST:PORT).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
build/client/posefair smooth data/freiburg1_xyz-groundtruth.txt \
  -o out/freiburg1_xyz-smoothed.txt --report out/freiburg1_xyz-report.json \
  --plot out/freiburg1_xyz-plot.png
