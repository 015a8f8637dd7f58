#!/bin/sh
# Ranking benchmark, one command: bench/rank/run.sh [--out DIR] [--net NET] [dtt-bench-rank options]
# Learns the 8 LM-O objects from their meshes with dtt-train (the LM-O benchmark's views: 89
# viewpoints, in-plane -30..30 by 15, distances 560-1300 mm, pyramid 5,8,8) into DIR/lmo.dtt
# unless it is there, then runs dtt-bench-rank with the committed network. DIR defaults to
# out/bench-rank; --data defaults to $DTT_DATA, else ../shared/data beside the project.
set -e
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${DTT_BUILD:-$root/build}
out=$root/out/bench-rank
net=$root/models/rank/lmo-rank.json
if [ "$1" = "--out" ]; then out=$2; shift 2; fi
if [ "$1" = "--net" ]; then net=$2; shift 2; fi
if [ ! -f "$build/build.ninja" ]; then
  echo "bench/rank: no meson build in $build (run: meson setup $build, or set DTT_BUILD)" >&2
  exit 1
fi
ninja -C "$build" bench/rank/dtt-bench-rank tools/dtt-train/dtt-train >/dev/null
data="${DTT_DATA:-$root/../shared/data}"
export DTT_DATA="$data"
mkdir -p "$out"
start=$(date +%s)
if [ ! -f "$out/lmo.dtt" ]; then
  for o in 1:ape 5:can 6:cat 8:driller 9:duck 10:eggbox 11:glue 12:holepuncher; do
    id=${o%%:*}; name=${o#*:}
    "$build/tools/dtt-train/dtt-train" --mesh "$data/lmo/models/$(printf 'obj_%06d.ply' "$id")" \
      --camera "$data/lmo/camera.json" --name "$name" --output "$out/lmo.dtt.part" \
      --subdivisions 2 --inplane -30:30:15 --distances 560,740,980,1300 --pyramid 5,8,8 --features 63
  done
  mv "$out/lmo.dtt.part" "$out/lmo.dtt"
fi
"$build/bench/rank/dtt-bench-rank" --net "$net" --model "$out/lmo.dtt" --out "$out/summary.json" "$@"
echo "bench/rank: took $(( $(date +%s) - start )) s" >&2
