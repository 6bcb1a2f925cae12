#!/usr/bin/env bash
# Trains the detector on a generated dataset of the six built-in objects, once from the shipped
# pretrained weights and once from random weights, and scores each exported ONNX with
# `cad2skill val`: the numbers and curves docs/training.md reports. First, bench_train's images/s
# fed from pre-made batches, from the loader with mosaic and without, with the per-stage split.
# Not a test (it takes tens of minutes on 2 cores).
#
#   bench/train_benchmark.sh [OUT_DIR] [SCENES] [EPOCHS] [IMGSZ]
# Defaults: out/bench_train, 40 scenes x 25 views at 320x240 (800 train / 200 val), 30 epochs, 320.
# STARTS="pretrained none" (the default) chooses the starts; SPEED=0 skips bench_train; SIZE
# (320x240) is the rendered image size, VIEWS (25) the cameras per scene; SETS, key=value items
# split at spaces, goes to `generate` as one --set each (e.g. SETS="objects.2.instances=1");
# NBS (64) and CLOSE_MOSAIC (EPOCHS / 5) go to bench/finetune_curves.sh.
set -euo pipefail
out=${1:-out/bench_train}
scenes=${2:-40}
epochs=${3:-30}
imgsz=${4:-320}
starts=${STARTS:-pretrained none}
size=${SIZE:-320x240}
views=${VIEWS:-25}
bin=${CAD2SKILL:-build/cad2skill}
sets=()
read -r -a kvs <<< "${SETS:-}"
for kv in "${kvs[@]}"; do sets+=(--set "$kv"); done
mkdir -p "$out"
t0=$(date +%s)
"$bin" generate --config configs/paper.yaml --scenes "$scenes" --views "$views" --spp 8 \
  --size "$size" "${sets[@]}" --out "$out/data"
t1=$(date +%s)
train_images=$(find "$out/data/images/train" -type f | wc -l)
val_images=$(find "$out/data/images/val" -type f | wc -l)
echo "generate: $((t1 - t0)) s for $((train_images + val_images)) images ($train_images train / $val_images val)"
if [[ ${SPEED:-1} != 0 ]]; then
  bench=${BENCH_TRAIN:-build/bench/bench_train}
  "$bench" --data "$out/data/data.yaml" --imgsz "$imgsz" --batch 16 --batches 20 2> /dev/null \
    | tee "$out/speed.txt"
fi
bench/finetune_curves.sh "$out/data/data.yaml" "$out" "$epochs" "$imgsz" $starts
