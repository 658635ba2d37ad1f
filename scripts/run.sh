#!/usr/bin/env bash
# The main job: set up, build, and smooth the bundled real trajectory with `posefair smooth`
# in the default mode, with a before/after plot, then the bundled skeleton take (BVH, every
# joint in one request) with its world-space report and a plot of the most displaced joint
# (the service runs in-process; the same commands take --server HOST:PORT).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
build/client/posefair smooth data/freiburg1_xyz-groundtruth.txt \
  -o out/freiburg1_xyz-smoothed.txt --report out/freiburg1_xyz-report.json \
  --plot out/freiburg1_xyz-plot.png
build/client/posefair smooth data/cmu_131_01_walk_2s.bvh \
  -o out/cmu_131_01_walk_2s-smoothed.bvh --report out/cmu_131_01_walk_2s-report.json \
  --plot out/cmu_131_01_walk_2s-plot.png
