#!/usr/bin/env bash
# Do the pretrained weights transfer to parts that neither the pretraining set nor the paper has?
# Five new parts (build/assets/make_shapes --set transfer: a cross, a Z-profile, a gear with a
# bore, a frustum and a pyramid, written as binary STL and checked closed with `mesh-info`), in
# the randomized BOP room (bench/pretrain_scenes.yaml, one colour per class as in the paper),
# rasterized at 320 x 240; then bench/finetune_curves.sh trains from the pretrained weights and
# from random weights with the same recipe and prints both curves (docs/training.md).
#
#   bench/transfer_benchmark.sh [OUT_DIR] [SCENES] [EPOCHS]
# Defaults: out/bench_transfer, 24 scenes x 25 views (about 480 train / 120 val), 10 epochs.
set -euo pipefail
out=${1:-out/bench_transfer}
scenes=${2:-24}
epochs=${3:-10}
bin=${CAD2SKILL:-build/cad2skill}
shapes=${MAKE_SHAPES:-build/assets/make_shapes}
mkdir -p "$out"
"$shapes" "$out/shapes" --set transfer --per-family 1 --seed 1 --format stl --instances 3 5 \
  --collision hull
for f in "$out"/shapes/*.stl; do
  "$bin" mesh-info "$f" > "$f.info"
  grep -q '^closed: true' "$f.info" || { echo "$f: not a closed mesh" >&2; exit 1; }
done
cat "$out/shapes/objects.yaml" bench/pretrain_scenes.yaml > "$out/shapes/transfer.yaml"
t0=$(date +%s)
"$bin" generate --config "$out/shapes/transfer.yaml" --set seed=3 --set materials.color_jitter=0.05 \
  --scenes "$scenes" --views 25 --size 320x240 --renderer raster --out "$out/data"
echo "generate: $(($(date +%s) - t0)) s"
bench/finetune_curves.sh "$out/data/data.yaml" "$out" "$epochs" 320 pretrained none
