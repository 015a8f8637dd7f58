#!/usr/bin/env bash
# examples/python/detect_probe.py (gst-python, a pad probe reading the ROI metas) on the demo
# clip: every frame comes through, ids are unique per frame, and the detections are those that
# dttjson writes from the same pipeline.
#   usage: python_example.sh SOURCE_ROOT BUILD_ROOT
set -euo pipefail
src=$1
build=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Debian's Python, which has gst-python (python3-gst-1.0); not a virtualenv's.
py=${DTT_PYTHON:-/usr/bin/python3}
"$py" -c 'import gi; gi.require_version("Gst", "1.0"); gi.require_version("GstVideo", "1.0")' ||
  { echo "python-example: $py lacks gst-python (Debian python3-gst-1.0 gir1.2-gst-plugins-base-1.0)" >&2; exit 1; }
export GST_PLUGIN_PATH="$build/plugins/dtt"
export GST_REGISTRY="$tmp/registry.bin"
data="$src/examples/data/pin"
"$build/tools/dtt-train/dtt-train" --image "$data/train.png" --auto-mask --name pin --rotations 0:355:10 \
  --scales 0.8:1.2:0.2 --output "$tmp/pin.dtt" 2>"$tmp/train.log" || { cat "$tmp/train.log"; exit 1; }
gst-launch-1.0 -q multifilesrc location="$data/frames/%02d.jpg" start-index=0 stop-index=7 \
  caps="image/jpeg,framerate=2/1" ! jpegparse ! avimux ! filesink location="$tmp/clip.avi"
gst-launch-1.0 -q filesrc location="$tmp/clip.avi" ! decodebin ! videoconvert ! video/x-raw,format=BGR ! \
  dttgradient model="$tmp/pin.dtt" ! dttmatch model="$tmp/pin.dtt" threshold=80 ! dttnms ! \
  dttjson location="$tmp/dttjson.jsonl" ! fakesink
"$py" "$src/examples/python/detect_probe.py" "$tmp/pin.dtt" "$tmp/clip.avi" --threshold 80 --json >"$tmp/probe.jsonl"
"$py" - "$tmp/probe.jsonl" "$tmp/dttjson.jsonl" <<'PY'
import json, sys
probe = [json.loads(l) for l in open(sys.argv[1])]
ref = [json.loads(l) for l in open(sys.argv[2])]
assert len(probe) == len(ref) == 8, (len(probe), len(ref))
total = 0
for n, (p, r) in enumerate(zip(probe, ref)):
    assert p["frame"] == n
    ids = [d["id"] for d in p["detections"]]
    assert len(set(ids)) == len(ids) and min(ids, default=1) >= 1, f"frame {n}: ids {ids}"
    # dttjson rounds scores to 0.1; the probe reads the meta's double.
    got = sorted((d["object"], d["template_id"], d["score"]) for d in p["detections"])
    want = sorted((o["object"], o["template_id"], o["score"]) for o in r["objects"])
    same = len(got) == len(want) and all(g[:2] == w[:2] and abs(g[2] - w[2]) <= 0.051 for g, w in zip(got, want))
    assert same, f"frame {n}: probe {got} != dttjson {want}"
    total += len(got)
assert total >= 8, f"only {total} detections in 8 frames"
print(f"python-example: 8 frames, {total} detections, the same as dttjson's")
PY
