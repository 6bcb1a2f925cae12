#!/usr/bin/env bash
# The imitation chain on synthetic demonstrations with ground truth: five camera views x SEEDS
# seeds at SIZE (default 640x360), each imitated in up to three ways (MODES):
#   truth  pieces and hand from the truth labels, a fraction DROP of them dropped at random
#   auto   pieces from the truth labels, the hand from the RGB-D foreground (--hand auto)
#   own    pieces from the detector the quick pipeline trains (MODEL), the hand from the
#          foreground: no truth and no hand model at all
# Prints per run the order check, the worst grasp and release errors (frames), the least
# per-piece coverage (frames tracked / frames where the piece is at least half visible) and the
# hand point's median distance to the truth's palm centre: the tables in docs/imitation.md.
# Not a test (one to two minutes per demonstration on 2 cores). A demonstration already made
# with the same settings is reused (simulate-demo resumes).
#
#   bench/imitation_benchmark.sh [OUT_DIR] [SEEDS] [DROP]
#   CAMERAS="left side" MODES="own" MODEL=runs/quick/train/best.onnx SIZE=640x360 ...
#   FIRST_SEED=3 ...: seeds FIRST_SEED..FIRST_SEED+SEEDS-1 (new recordings: a held-out check of
#     settings chosen on seeds 1 and 2)
#   REUSE=1 SET="imitate.gate.seed=best" MODES=own ...: own runs from the detections that the
#     last own run saved (kept in OUT/saved/), with --set overrides
set -euo pipefail
out=${1:-out/bench_imitation}
seeds=${2:-2}
drop=${3:-0.2}
bin=${CAD2SKILL:-build/cad2skill}
model=${MODEL:-runs/quick/train/best.onnx}
size=${SIZE:-640x360}
modes=${MODES:-truth auto own}
mkdir -p "$out"
field() {  # field FILE KEY: a number from evaluation.json
  sed -n "s/^  \"$2\": \([-0-9.e]*\),\{0,1\}$/\1/p" "$1" | head -1
}
printf "%-6s %-4s %-6s %-8s %-6s %-8s %-9s %-8s %-6s\n" camera seed mode order grasp release \
  coverage hand_mm s
for camera in ${CAMERAS:-front high left right side}; do
  for seed in $(seq "${FIRST_SEED:-1}" $(( ${FIRST_SEED:-1} + seeds - 1 ))); do
    demo="$out/demo_${camera}_$seed"
    "$bin" simulate-demo --config configs/demo_paper.yaml --camera "$camera" --seed "$seed" \
      --size "$size" --out "$demo" > "$demo.txt" 2>&1 ||
      { echo "simulate-demo failed for $camera $seed: $(tail -1 "$demo.txt")" >&2; exit 1; }
    for mode in $modes; do
      run="$out/imitate_${mode}_${camera}_$seed"
      case $mode in
        truth) args=(--detections "$demo/truth/labels" --data "$demo/truth/data.yaml" --hand none
                     --drop-detections "$drop" --seed "$seed") ;;
        auto) args=(--detections "$demo/truth/labels" --data "$demo/truth/data.yaml" --hand auto) ;;
        own)
          # REUSE=1: the detections an earlier own run saved (imitate writes them), not the
          # model again: the same chain in a tenth of the time, for trying settings (SET).
          if [ "${REUSE:-0}" = 1 ] && [ -f "$run/detections/data.yaml" ]; then
            mkdir -p "$out/saved" && rm -rf "$out/saved/${camera}_$seed" &&
              mv "$run/detections" "$out/saved/${camera}_$seed"
          fi
          if [ "${REUSE:-0}" = 1 ] && [ -f "$out/saved/${camera}_$seed/data.yaml" ]; then
            args=(--detections "$out/saved/${camera}_$seed"
                  --data "$out/saved/${camera}_$seed/data.yaml" --hand auto)
          else
            args=(--objects "$model" --hand auto)
          fi ;;
        *) echo "unknown mode $mode" >&2; exit 2 ;;
      esac
      start=$(date +%s.%N)
      # SET="key=value ...": --set overrides for every run.
      sets=(); for kv in ${SET:-}; do sets+=(--set "$kv"); done
      "$bin" imitate "$demo" "${args[@]}" "${sets[@]}" --fixtures grayBox,blueBox \
        --truth "$demo/truth/events.json" --out "$run" > "$run.txt" 2>&1 || true
      seconds=$(echo "$(date +%s.%N) - $start" | bc)
      line=$(grep '^truth:' "$run.txt" || echo "truth: FAILED")
      order=$(echo "$line" | sed -n 's/.*order \([A-Za-z]*\);.*/\1/p')
      grasp=$(echo "$line" | sed -n 's/.*grasp error| \([0-9]*\) frames.*/\1/p')
      release=$(echo "$line" | sed -n 's/.*release error| \([0-9]*\) frames.*/\1/p')
      coverage=-
      hand=-
      if [ -f "$run/evaluation.json" ]; then
        coverage=$(field "$run/evaluation.json" min_coverage)
        hand=$(field "$run/evaluation.json" hand_median_error_m)
        hand=$(echo "$hand * 1000" | bc -l | xargs printf "%.1f")
        coverage=$(printf "%.3f" "$coverage")
      fi
      printf "%-6s %-4s %-6s %-8s %-6s %-8s %-9s %-8s %-6.0f\n" "$camera" "$seed" "$mode" \
        "${order:-FAILED}" "${grasp:--}" "${release:--}" "$coverage" "$hand" "$seconds"
    done
  done
done
