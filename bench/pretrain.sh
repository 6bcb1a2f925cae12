#!/usr/bin/env bash
# Makes the detector's pretrained weights that ship in assets/models/ (docs/training.md,
# "Pretrained weights"): procedural CAD-like parts (build/assets/make_shapes --set pretrain: ten
# families of small parts and three of large trays, bins and blocks, none of them the paper's six
# objects), dropped into the randomized BOP room of bench/pretrain_scenes.yaml with colours and
# materials drawn per instance, rasterized and path traced at 320 x 240; a `n` model trained on
# them from random weights, validated, and written as start weights with a manifest (how it was
# made, its metrics, its sha256). Same arguments, same bytes. Not a test: about 40 minutes on
# this 2-core machine.
#
#   bench/pretrain.sh [OUT_DIR] [RASTER_SCENES] [TRACED_SCENES] [EPOCHS] [MODELS_DIR]
# Defaults: out/pretrain, 80 rasterized + 12 path-traced scenes x 25 views, 20 epochs,
# assets/models (the shipped file is replaced). NBS (the nominal batch, 64) and CLOSE_MOSAIC (3)
# go to `train` (--nbs, --close-mosaic).
set -euo pipefail
out=${1:-out/pretrain}
raster=${2:-80}
traced=${3:-12}
epochs=${4:-20}
models=${5:-assets/models}
nbs=${NBS:-64}
close=${CLOSE_MOSAIC:-3}
bin=${CAD2SKILL:-build/cad2skill}
shapes=${MAKE_SHAPES:-build/assets/make_shapes}
name=yolov8n-obb-shapes
mkdir -p "$out" "$models"
t0=$(date +%s)
"$shapes" "$out/shapes" --set pretrain --per-family 2 --seed 1 --instances 1 2 --collision hull
cat "$out/shapes/objects.yaml" bench/pretrain_scenes.yaml > "$out/shapes/pretrain.yaml"
"$bin" generate --config "$out/shapes/pretrain.yaml" --scenes "$raster" --views 25 --size 320x240 \
  --renderer raster --out "$out/raster"
"$bin" generate --config "$out/shapes/pretrain.yaml" --set seed=2 --scenes "$traced" --views 25 \
  --size 320x240 --renderer pathtrace --spp 8 --out "$out/pathtrace"
# One dataset of both: the rasterized data.yaml's names, both folders per split.
{
  echo "# The pretraining set: rasterized and path-traced scenes (bench/pretrain.sh)."
  echo "train: [raster/images/train, pathtrace/images/train]"
  echo "val: [raster/images/val, pathtrace/images/val]"
  sed -n '/^nc:/,$p' "$out/raster/data.yaml"
} > "$out/data.yaml"
t1=$(date +%s)
"$bin" train --data "$out/data.yaml" --weights none --epochs "$epochs" --imgsz 320 --batch 16 \
  --model n --close-mosaic "$close" --nbs "$nbs" --seed 0 --out "$out/run" 2> "$out/train.log"
t2=$(date +%s)
"$bin" val --model "$out/run/best.onnx" --data "$out/data.yaml" --split val --out "$out/val" \
  | tee "$out/val.txt"
"$bin" export --weights "$out/run/weights/best.pt" --out "$models/$name.pt"
t3=$(date +%s)
train_images=$(find "$out/raster/images/train" "$out/pathtrace/images/train" -type f | wc -l)
val_images=$(find "$out/raster/images/val" "$out/pathtrace/images/val" -type f | wc -l)
read -r _ v_images v_instances v_p v_r v_map50 v_map50_95 < <(grep -E '^ *all ' "$out/val.txt" | head -1)
sha=$(sha256sum "$models/$name.pt" | cut -d' ' -f1)
bytes=$(stat -c %s "$models/$name.pt")
cat > "$models/$name.json" <<JSON
{
  "file": "$name.pt",
  "sha256": "$sha",
  "bytes": $bytes,
  "model": "n",
  "format": "cad2skill start weights (EMA weights and metadata; train --weights pretrained)",
  "classes": $(sed -n 's/^  [0-9]*: \(.*\)$/"\1"/p' "$out/raster/data.yaml" | paste -sd, | sed 's/^/[/; s/$/]/'),
  "made_by": "NBS=$nbs CLOSE_MOSAIC=$close bench/pretrain.sh $out $raster $traced $epochs $models",
  "commands": [
    "$shapes $out/shapes --set pretrain --per-family 2 --seed 1 --instances 1 2 --collision hull",
    "cat $out/shapes/objects.yaml bench/pretrain_scenes.yaml > $out/shapes/pretrain.yaml",
    "$bin generate --config $out/shapes/pretrain.yaml --scenes $raster --views 25 --size 320x240 --renderer raster --out $out/raster",
    "$bin generate --config $out/shapes/pretrain.yaml --set seed=2 --scenes $traced --views 25 --size 320x240 --renderer pathtrace --spp 8 --out $out/pathtrace",
    "$bin train --data $out/data.yaml --weights none --epochs $epochs --imgsz 320 --batch 16 --model n --close-mosaic $close --nbs $nbs --seed 0 --out $out/run",
    "$bin export --weights $out/run/weights/best.pt --out $models/$name.pt"
  ],
  "data": {"train_images": $train_images, "val_images": $val_images, "imgsz": 320},
  "metrics": {"split": "val", "images": $v_images, "instances": $v_instances, "precision": $v_p,
              "recall": $v_r, "map50": $v_map50, "map50_95": $v_map50_95},
  "seconds": {"data": $((t1 - t0)), "train": $((t2 - t1)), "validate_export": $((t3 - t2))}
}
JSON
echo "data: $((t1 - t0)) s for $((train_images + val_images)) images ($train_images train / $val_images val)"
echo "train: $((t2 - t1)) s for $epochs epochs"
echo "$models/$name.pt: $bytes bytes, sha256 $sha"
