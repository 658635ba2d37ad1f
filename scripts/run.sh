#!/usr/bin/env bash
# The main job: set up, build, and smooth the bundled real trajectory.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
build/client/posefair_demo data/freiburg1_xyz-groundtruth.txt out/freiburg1_xyz-smoothed.txt
