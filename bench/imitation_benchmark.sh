#!/usr/bin/env bash
# The imitation chain on synthetic demonstrations with ground truth: five camera views x SEEDS
# seeds at 320x180, detections from the truth labels with a fraction dropped at random. Prints
# the order check and the worst grasp and release errors per run: the table in
# docs/imitation.md. Not a test (about half a minute per demonstration on 2 cores).
#
#   bench/imitation_benchmark.sh [OUT_DIR] [SEEDS] [DROP]   (CAMERAS="left side" for a subset)
set -euo pipefail
out=${1:-out/bench_imitation}
seeds=${2:-2}
drop=${3:-0.2}
bin=${CAD2SKILL:-build/cad2skill}
mkdir -p "$out"
printf "%-6s %-4s %-8s %-6s %-6s %-9s %-9s\n" camera seed order grasp release hand_dv obj_dv
for camera in ${CAMERAS:-front high left right side}; do
  for seed in $(seq 1 "$seeds"); do
    demo="$out/demo_${camera}_$seed"
    rm -rf "$demo"
    "$bin" simulate-demo --config configs/demo_paper.yaml --camera "$camera" --seed "$seed" \
      --size 320x180 --out "$demo" > "$demo.txt" 2> /dev/null
    "$bin" imitate "$demo" --detections "$demo/truth/labels" --data "$demo/truth/data.yaml" \
      --drop-detections "$drop" --seed "$seed" --truth "$demo/truth/events.json" \
      --out "$out/imitate_${camera}_$seed" > "$out/imitate_${camera}_$seed.txt" 2>&1 || true
    line=$(grep '^truth:' "$out/imitate_${camera}_$seed.txt" || echo "truth: FAILED")
    order=$(echo "$line" | sed -n 's/.*order \([A-Za-z]*\);.*/\1/p')
    grasp=$(echo "$line" | sed -n 's/.*grasp error| \([0-9]*\) frames.*/\1/p')
    release=$(echo "$line" | sed -n 's/.*release error| \([0-9]*\) frames.*/\1/p')
    valid=$(grep '^valid depth' "$demo.txt" | sed 's/valid depth: hand \([0-9.]*\)%, objects \([0-9.]*\)%/\1 \2/')
    printf "%-6s %-4s %-8s %-6s %-6s %-9s %-9s\n" "$camera" "$seed" "${order:-FAILED}" "${grasp:--}" \
      "${release:--}" $valid
  done
done
