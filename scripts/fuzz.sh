#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) into build-fuzz/ and runs each on a
# corpus seeded from ../shared/data (or the bundled file) for FUZZ_SECONDS in all (default 60),
# after replaying the regression inputs of tests/fuzz/regressions/. Exits non-zero on a crash,
# whose input is left in build-fuzz/crashes/ (add it to tests/fuzz/regressions/).
# Longer runs: FUZZ_SECONDS=3600 bash scripts/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/.."
B=${FUZZ_BUILD_DIR:-build-fuzz}
TOTAL=${FUZZ_SECONDS:-60}
CC=clang CXX=clang++ cmake -S . -B "$B" -DPOSEFAIR_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$B" -j"$(nproc)" --target request_fuzzer stream_fuzzer trajectory_fuzzer bvh_fuzzer make_seeds
mkdir -p "$B/corpus/request" "$B/corpus/stream" "$B/corpus/trajectory" "$B/corpus/bvh" "$B/crashes"
seeds=(data/*.txt)
if [ -d ../shared/data ]; then seeds+=(../shared/data/*.txt); fi
"$B/tests/fuzz/make_seeds" "$B/corpus" "${seeds[@]}"
# A BVH seed under the length limit: the bundled take's header and first 20 frames.
awk '/^Frames:/ {print "Frames: 20"; next} {print} /^Frame Time:/ {n = 1; next} n && ++k >= 20 {exit}' \
  data/cmu_131_01_walk_2s.bvh >"$B/corpus/bvh/seed.bvh"
export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1
for f in request stream trajectory bvh; do
  fuzzer="$B/tests/fuzz/${f}_fuzzer"
  regressions=(tests/fuzz/regressions/"$f"-*)
  if [ -e "${regressions[0]}" ]; then "$fuzzer" "${regressions[@]}"; fi
  echo "fuzz: $f for $((TOTAL / 4)) s" >&2
  "$fuzzer" -max_total_time=$((TOTAL / 4)) -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    -artifact_prefix="$B/crashes/$f-" -print_final_stats=1 "$B/corpus/$f" 2>"$B/$f.log" \
    || { tail -40 "$B/$f.log" >&2; echo "fuzz: $f found a crash (build-fuzz/crashes/)" >&2; exit 1; }
  grep -E "stat::number_of_executed_units|cov:" "$B/$f.log" | tail -2 >&2
done
echo "fuzz: OK" >&2
