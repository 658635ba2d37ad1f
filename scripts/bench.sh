#!/usr/bin/env bash
# The benchmarks behind the README's figures: set up (plus Ceres Solver, for the comparison
# only), build, run the core benchmark and the Ceres comparison. Takes about 4 minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRA_PACKAGES="libceres-dev" scripts/setup.sh
build/bench/posefair_core_bench
echo
build/bench/posefair_ceres_bench
