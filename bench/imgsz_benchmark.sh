#!/usr/bin/env bash
# Accuracy per CPU-minute at the detector's input sizes (issue 20, "small pieces"): one dataset of
# the six built-in objects rendered at 640 x 480 (the quick preset's 48 scenes x 25 views,
# rasterized), then, for each size, a training run from the shipped pretrained weights of about
# the same training time (fewer epochs at the larger sizes), each best.onnx scored by `val` on the
# held-out split at its own size. Prints one table row per size; docs/training.md reports them.
# Not a test (about 40 minutes on 2 cores).
#
#   bench/imgsz_benchmark.sh [OUT_DIR] [SIZES]
# SIZES: IMGSZ:EPOCHS pairs, default "320:16 480:7 640:4" (epochs ~ 1 / imgsz^2: equal time).
set -euo pipefail
out=${1:-out/bench_imgsz}
sizes=${2:-320:16 480:7 640:4}
bin=${CAD2SKILL:-build/cad2skill}
mkdir -p "$out"
t0=$(date +%s)
"$bin" generate --config configs/paper.yaml --scenes 48 --views 25 --size 640x480 \
  --renderer raster --out "$out/data"
echo "generate: $(($(date +%s) - t0)) s"
printf "| imgsz | epochs | train s | images/s | mAP50 | mAP50-95 | per class mAP50 |\n" > "$out/table.md"
for pair in $sizes; do
  imgsz=${pair%%:*}
  epochs=${pair##*:}
  close=$(((epochs + 4) / 5))
  run=$out/run_$imgsz
  t1=$(date +%s)
  "$bin" train --data "$out/data/data.yaml" --weights pretrained --epochs "$epochs" \
    --imgsz "$imgsz" --batch 16 --model n --close-mosaic "$close" --seed 0 --out "$run" \
    2> "$out/train_$imgsz.log"
  t2=$(date +%s)
  "$bin" val --model "$run/best.onnx" --data "$out/data/data.yaml" --split val \
    --out "$out/val_$imgsz" > "$out/val_$imgsz.txt"
  rate=$(tail -n +2 "$run/results.csv" | awk -F, '{s += $11; n++} END {printf "%.1f", s / n}')
  all=$(awk '/^Recall/ {exit} $1 == "all" {print $6, $7}' "$out/val_$imgsz.txt")
  classes=$(awk '/^Recall/ {exit} NR > 2 && $1 != "all" && NF == 7 {printf "%s %s, ", $1, $6}' "$out/val_$imgsz.txt")
  echo "== imgsz $imgsz: $epochs epochs, train $((t2 - t1)) s ($rate images/s)"
  cat "$out/val_$imgsz.txt"
  printf "| %s | %s | %s | %s | %s | %s | %s |\n" "$imgsz" "$epochs" "$((t2 - t1))" "$rate" \
    ${all:-- -} "${classes%, }" >> "$out/table.md"
done
cat "$out/table.md"
