#!/usr/bin/env bash
# The benchmarks behind the README's figures: set up (plus Ceres Solver, for the comparison
# only), build, run the core, Ceres, service and stream benchmarks and the Python package against
# the C++ client. Takes about 5 minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRA_PACKAGES="libceres-dev" scripts/setup.sh
build/bench/posefair_core_bench
echo
build/bench/posefair_ceres_bench
echo
build/bench/posefair_service_bench 2>/dev/null  # its per-call log lines go to stderr
echo
build/bench/posefair_stream_bench 2>/dev/null
echo
PYTHONPATH=build/python /usr/bin/python3 bench/python_client_bench.py \
  build/server/posefair-server build/tests/python/cpp_client_roundtrip
