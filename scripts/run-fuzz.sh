#!/usr/bin/env bash
# Runs every libFuzzer target of build-fuzz/ for SECONDS each (default 60), starting from the
# committed corpus (fuzz/corpus/TARGET) and keeping what it finds in build-fuzz/corpus/TARGET,
# so the committed corpus changes only by hand. A crash stops with the target's report and the
# input (build-fuzz/crash-*); fix it and add the input to fuzz/corpus/TARGET as a regression.
#
#   scripts/run-fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
for target in config scene_json obb_line data_yaml ply image dmp_json bag; do
  bin=build-fuzz/fuzz/fuzz_$target
  work=build-fuzz/corpus/$target
  mkdir -p "$work"
  log=build-fuzz/fuzz_$target.log
  if ! "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix=build-fuzz/ "$work" "fuzz/corpus/$target" > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "fuzz: $target failed (log $log)" >&2
    exit 1
  fi
  runs=$(grep -o 'Done [0-9]* runs' "$log" | tail -1 || true)
  echo "fuzz: $target: ${runs:-done} in ${seconds} s, no crash"
done
