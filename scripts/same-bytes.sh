#!/bin/bash
# Behaviour unchanged by a refactoring: run the same small jobs with two cad2skill binaries (for
# example the build before a change, copied aside, and the build after it) and compare every
# output file byte for byte.
#
#   cp build/cad2skill /tmp/cad2skill.before      # before the change
#   ...change, rebuild...
#   scripts/same-bytes.sh /tmp/cad2skill.before build/cad2skill /tmp/same-bytes
#
# The jobs: a path-traced and a rasterized dataset (generate), demonstration frames from both
# renderers (simulate-demo), a whole small demonstration through imitate (truth labels) and
# plan (waypoints and URScript). Exit status 0 when every file is identical; otherwise the files
# that differ are listed. Logs (which hold timings) are not compared.
set -euo pipefail

if [ $# -ne 3 ]; then
  echo "usage: $0 BINARY_BEFORE BINARY_AFTER WORK_FOLDER" >&2
  exit 2
fi
before=$(realpath "$1")
after=$(realpath "$2")
work=$(realpath -m "$3")
mkdir -p "$work"
cd "$(dirname "$0")/.."

jobs() {
  local bin=$1 out=$2
  rm -rf "$out"
  mkdir -p "$out"
  "$bin" generate --config configs/paper.yaml --out "$out/generate_pathtrace" --scenes 2 --views 2 \
    --spp 4 --size 160x120 --renderer pathtrace
  "$bin" generate --config configs/paper.yaml --out "$out/generate_raster" --scenes 2 --views 2 \
    --size 160x120 --renderer raster
  "$bin" simulate-demo --config configs/demo_paper.yaml --out "$out/demo_pathtrace" --size 64x36 \
    --frames 100:102 --renderer pathtrace --set look.spp=2
  "$bin" simulate-demo --config configs/demo_paper.yaml --out "$out/demo" --size 96x54
  "$bin" imitate "$out/demo" --detections "$out/demo/truth/labels" \
    --data "$out/demo/truth/data.yaml" --truth "$out/demo/truth/events.json" --out "$out/imitate"
  "$bin" plan --task "$out/imitate/task.json" --start 0.3,0.2,0.4 --out "$out/plan"
}

for side in before after; do
  bin=$before
  [ "$side" = after ] && bin=$after
  echo "$side: $bin" >&2
  # Both sides run in the same folder (outputs record the recording's path), then move aside.
  if ! jobs "$bin" "$work/run" > "$work.$side.log" 2>&1; then
    echo "$side: a job failed; see $work.$side.log" >&2
    exit 1
  fi
  rm -rf "${work:?}/$side"
  mv "$work/run" "$work/$side"
done

list() { (cd "$1" && find . -type f ! -name '*.log' ! -name 'timings*' | LC_ALL=C sort); }
if ! diff <(list "$work/before") <(list "$work/after") > /dev/null; then
  echo "the two runs wrote different sets of files:" >&2
  diff <(list "$work/before") <(list "$work/after") >&2 || true
  exit 1
fi
differ=0
total=0
while read -r file; do
  total=$((total + 1))
  if ! cmp -s "$work/before/$file" "$work/after/$file"; then
    echo "differs: $file" >&2
    differ=$((differ + 1))
  fi
done < <(list "$work/before")
echo "$total files compared, $differ differ"
[ "$differ" -eq 0 ]
