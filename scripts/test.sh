#!/usr/bin/env bash
# The whole test suite: set up, build, run every test with ctest, then a short fuzz run of every
# outside-bytes entry point (scripts/fuzz.sh: about 60 s plus its clang build; SKIP_FUZZ=1 skips
# it, e.g. for the sanitizer build below it in the README).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -j"$(nproc)" --timeout 600
if [ -z "${SKIP_FUZZ:-}" ]; then bash scripts/fuzz.sh; fi
