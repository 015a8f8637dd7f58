#!/usr/bin/env bash
# The ranking network's training script runs end to end in CI: a few cut-outs, a few training
# steps, ONNX export (the script itself checks cv2.dnn against PyTorch), and the result loads
# and ranks in the C++ engine (dtt-rank). Not the committed network: core-rank checks that one.
# Usage: rank_train_tiny.sh RENDER_CUTOUTS DTT_RANK
set -euo pipefail
cutouts_bin=$1 rank_bin=$2
root=$(cd "$(dirname "$0")/../.." && pwd)
py=${DTT_PYTHON:-/usr/bin/python3}
data=${DTT_DATA:-$DTT_DATA_DEFAULT}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$py" -c 'import torch, onnx, cv2' || { echo "rank_train_tiny: $py lacks torch, onnx or cv2 (Debian python3-torch python3-onnx python3-opencv)" >&2; exit 1; }
m=$data/lmo/models
# The cut-out renderer refuses bad input with a usage error (2) or a failure naming the file (1).
set +e
"$cutouts_bin" --camera "$data/lmo/camera.json" --out "$work/x" --mesh nomesh 2>/dev/null; [ $? = 2 ] || { echo "rank_train_tiny: --mesh without NAME= accepted" >&2; exit 1; }
"$cutouts_bin" --camera "$data/lmo/camera.json" --out "$work/x" --mesh a=$m/obj_000001.ply --distance 900:100 2>/dev/null; [ $? = 2 ] || { echo "rank_train_tiny: a reversed --distance accepted" >&2; exit 1; }
"$cutouts_bin" --camera "$data/lmo/camera.json" --out "$work/x" --mesh a=/nonexistent.ply 2>"$work/err"; [ $? = 1 ] || { echo "rank_train_tiny: a missing mesh accepted" >&2; exit 1; }
grep -q /nonexistent.ply "$work/err" || { echo "rank_train_tiny: the error does not name the mesh" >&2; exit 1; }
set -e
"$cutouts_bin" --camera "$data/lmo/camera.json" --out "$work/cut" --views 4 --seed 3 \
  --mesh ape="$m/obj_000001.ply" --mesh duck="$m/obj_000009.ply" --mesh cat="$m/obj_000006.ply" 2>/dev/null
test "$(cat "$work/cut/objects.txt" | tr '\n' ' ')" = "ape duck cat "
"$py" "$root/tools/dtt-rank-train/train_rank.py" train --tiny --cutouts "$work/cut" --out "$work/tiny" \
  --steps 5 --batch 8 --val 16 --threads 2 --workers 0 --no-real-eval --data "$data" --size 64
for f in tiny.onnx tiny.json; do test -s "$work/$f" || { echo "rank_train_tiny: $f missing" >&2; exit 1; }; done
# --size sets the network's input, and the descriptor says so (dtt-rank below cuts its crops to it).
"$py" -c 'import json,sys; s = json.load(open(sys.argv[1]))["input"]["size"]; assert s == 64, s' "$work/tiny.json"
out=$("$rank_bin" --net "$work/tiny.json" "$data/lmo/test/000002/rgb/000017.png")
echo "$out"
# One line, the three objects, scores summing to 1.
echo "$out" | "$py" -c '
import json, sys
line = json.loads(sys.stdin.read())
names = sorted(r["object"] for r in line["ranking"])
assert names == ["ape", "cat", "duck"], names
assert abs(sum(r["score"] for r in line["ranking"]) - 1) < 1e-4
'
# The prototypes command remakes every prototype from composites (they change, and the
# descriptor records how), then prototype adds an object from its cut-outs, and dtt-rank lists
# it (how well such an object ranks is measured in BENCHMARKS.md).
before=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["objects"][0]["prototype"][:3])' "$work/tiny.json")
"$py" "$root/tools/dtt-rank-train/train_rank.py" prototypes --descriptor "$work/tiny.json" --cutouts "$work/cut" --samples 16
"$py" - "$work/tiny.json" "$before" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
assert d["prototypes_from"]["samples"] == 16, d.get("prototypes_from")
p = d["objects"][0]["prototype"]
assert str(p[:3]) != sys.argv[2], "the prototype did not change"
assert abs(math.sqrt(sum(v * v for v in p)) - 1) < 1e-6
PY
if "$py" "$root/tools/dtt-rank-train/train_rank.py" prototypes --descriptor "$work/tiny.json" --cutouts "$work/none" 2>"$work/err"; then
  echo "rank_train_tiny: prototypes without cut-outs was accepted" >&2; exit 1
fi
grep -q "$work/none/ape" "$work/err" || { echo "rank_train_tiny: the error does not name the folder:" >&2; cat "$work/err" >&2; exit 1; }
"$cutouts_bin" --camera "$data/lmo/camera.json" --out "$work/new" --views 4 --seed 5 --mesh glue="$m/obj_000011.ply" 2>/dev/null
"$py" "$root/tools/dtt-rank-train/train_rank.py" prototype --descriptor "$work/tiny.json" --name glue \
  --cutouts "$work/new/glue" --samples 16
"$rank_bin" --net "$work/tiny.json" "$data/lmo/test/000002/rgb/000017.png" | "$py" -c '
import json, sys
names = sorted(r["object"] for r in json.loads(sys.stdin.read())["ranking"])
assert names == ["ape", "cat", "duck", "glue"], names
'
# A bad prefix folder is a clear error, not a traceback.
if "$py" "$root/tools/dtt-rank-train/train_rank.py" train --cutouts "$work/none" --out "$work/x" 2>"$work/err"; then
  echo "rank_train_tiny: a missing cut-out folder was accepted" >&2; exit 1
fi
grep -q "$work/none" "$work/err" || { echo "rank_train_tiny: the error does not name the folder:" >&2; cat "$work/err" >&2; exit 1; }
echo "rank_train_tiny: ok"
