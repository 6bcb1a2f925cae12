#!/usr/bin/env bash
# Seconds to produce a 60-second synthetic demonstration at 1280x720 with the rasterizer (the
# paper's task with a slower hand, so that it lasts about a minute): the number
# docs/demonstrations.md reports. Not a test (several minutes on 2 cores).
#
#   bench/demo_benchmark.sh [OUT_DIR] [CAMERA]
set -euo pipefail
out=${1:-out/bench_demo}
camera=${2:-front}
bin=${CAD2SKILL:-build/cad2skill}
rm -rf "$out"
t0=$(date +%s.%N)
"$bin" simulate-demo --config configs/demo_paper.yaml --camera "$camera" --out "$out" \
  --set "hand.speed_mps={uniform: [0.15, 0.21]}" --set "hand.pause_s={uniform: [0.7, 1.3]}" \
  2> "$out.log" | tee "$out.txt"
t1=$(date +%s.%N)
frames=$(find "$out/color" -name '*.png' | wc -l)
awk -v t0="$t0" -v t1="$t1" -v f="$frames" 'BEGIN {
  s = t1 - t0
  printf "wall: %.0f s for %d frames (%.1f s of video at 30 FPS): %.0f ms/frame, %.1fx real time\n",
         s, f, f / 30, 1000 * s / f, s / (f / 30) }'
du -sh "$out/color" "$out/depth" "$out/truth"
