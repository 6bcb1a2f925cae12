#!/usr/bin/env bash
# Trains on one dataset from each start given (pretrained, none, or a checkpoint), scores each
# exported ONNX with `cad2skill val`, and prints the per-epoch curves side by side (epoch, the
# training seconds so far, mAP50 and mAP50-95 of each start), for docs/training.md. Same
# recipe for every start: epochs, image size, batch 16, model n, seed 0, nominal batch NBS (64,
# Ultralytics', the numbers in docs/training.md; 16 is the quick preset's: a step each batch).
#
#   bench/finetune_curves.sh DATA_YAML OUT_DIR EPOCHS IMGSZ START [START ...]
#   NBS=16 CLOSE_MOSAIC=6 bench/finetune_curves.sh ...
set -euo pipefail
data=$1
out=$2
epochs=$3
imgsz=$4
shift 4
bin=${CAD2SKILL:-build/cad2skill}
close=${CLOSE_MOSAIC:-$((epochs / 5))}
nbs=${NBS:-64}
mkdir -p "$out"
for start in "$@"; do
  tag=$(basename "$start" .pt)
  t1=$(date +%s)
  "$bin" train --data "$data" --weights "$start" --epochs "$epochs" --imgsz "$imgsz" --batch 16 \
    --model n --close-mosaic "$close" --nbs "$nbs" --seed 0 --out "$out/run_$tag" 2> "$out/train_$tag.log"
  t2=$(date +%s)
  "$bin" val --model "$out/run_$tag/best.onnx" --data "$data" --split val --out "$out/val_$tag" \
    > "$out/val_$tag.txt"
  echo "== start: $start: train $((t2 - t1)) s for $epochs epochs at $imgsz ($(tail -n +2 \
    "$out/run_$tag/results.csv" | awk -F, '{s += $11; n++} END {printf "%.1f", s / n}') images/s)"
  cat "$out/val_$tag.txt"
done
# The curves: epoch, then per start the cumulative seconds, mAP50 and mAP50-95 of that epoch.
{
  printf "epoch"
  for start in "$@"; do
    tag=$(basename "$start" .pt)
    printf ",%s_s,%s_mAP50,%s_mAP50-95" "$tag" "$tag" "$tag"
  done
  printf "\n"
  paste -d, $(for start in "$@"; do
    tag=$(basename "$start" .pt)
    tail -n +2 "$out/run_$tag/results.csv" | awk -F, '{s += $10; printf "%d,%.0f,%s,%s\n", $1, s, $7, $8}' \
      > "$out/curve_$tag.csv"
    echo "$out/curve_$tag.csv"
  done) | awk -F, '{printf "%s", $1; for (i = 1; i <= NF; i += 4) printf ",%s,%s,%s", $(i+1), $(i+2), $(i+3); printf "\n"}'
} | tee "$out/curves.csv"
