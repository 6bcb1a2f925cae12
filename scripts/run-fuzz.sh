#!/usr/bin/env bash
# Runs every libFuzzer target of build-fuzz/ for SECONDS each (default 60), or, with RUNS, for
# that many inputs from seed 1 (the same inputs on every machine: make test), starting from the
# committed corpus (fuzz/corpus/TARGET) and keeping what it finds in build-fuzz/corpus/TARGET,
# so the committed corpus changes only by hand. A crash stops with the target's report and the
# input (build-fuzz/crash-*); fix it and add the input to fuzz/corpus/TARGET as a regression.
#
#   scripts/run-fuzz.sh [SECONDS] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
limit=(-max_total_time="$seconds")
what="in ${seconds} s"
if [[ -n ${2:-} ]]; then
  limit=(-runs="$2" -seed=1)
  what="from seed 1"
fi
for target in config scene_json obb_line data_yaml ply image dmp_json bag task_json manifest_json \
    onnx; do
  bin=build-fuzz/fuzz/fuzz_$target
  work=build-fuzz/corpus/$target
  if [[ -n ${2:-} ]]; then
    work=build-fuzz/corpus-smoke/$target  # afresh: only the committed corpus seeds the runs
    rm -rf "$work"
    # The ONNX target runs libonnx's shape inference in a child process per input (about 75
    # inputs/s here, against thousands for the others): a fifth of the runs.
    runs=$2
    [[ $target == onnx ]] && runs=$(( (runs + 4) / 5 ))
    limit=(-runs="$runs" -seed=1)
  fi
  mkdir -p "$work"
  log=build-fuzz/fuzz_$target.log
  if ! "$bin" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix=build-fuzz/ "$work" "fuzz/corpus/$target" > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "fuzz: $target failed (log $log)" >&2
    exit 1
  fi
  runs=$(grep -o 'Done [0-9]* runs' "$log" | tail -1 || true)
  echo "fuzz: $target: ${runs:-done} $what, no crash"
done
