#!/bin/sh
# The main job as a real pipeline: learn the pin from the bundled sample, record the bundled
# frames into a clip, replay it through dttgradient ! dttmatch (refined) ! dttnms ! dttoverlay ! dttjson
# into an annotated video, and print a summary.
#   BUILD_DIR  meson build folder (default: build)
#   OUT_DIR    where the results go (default: out/demo)
set -eu
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
OUT_DIR=${OUT_DIR:-out/demo}
DATA=examples/data/pin
TRAIN="$BUILD_DIR/tools/dtt-train/dtt-train"
PLUGIN_DIR="$BUILD_DIR/plugins/dtt"
for f in "$TRAIN" "$PLUGIN_DIR/libgstdtt.so"; do
  [ -e "$f" ] || { echo "demo: $f not found; build first (meson setup $BUILD_DIR && ninja -C $BUILD_DIR)" >&2; exit 1; }
done
mkdir -p "$OUT_DIR"
export GST_PLUGIN_PATH="$PLUGIN_DIR"
export GST_REGISTRY="$OUT_DIR/gst-registry.bin"

echo "demo: learning 'pin' from $DATA/train.png"
"$TRAIN" --image "$DATA/train.png" --auto-mask --name pin --rotations 0:355:5 --scales 0.8:1.2:0.1 \
  --output "$OUT_DIR/pin.dtt" --overwrite 2>"$OUT_DIR/train.log" || { cat "$OUT_DIR/train.log" >&2; exit 1; }
tail -n 1 "$OUT_DIR/train.log"

echo "demo: recording $DATA/frames into $OUT_DIR/clip.avi"
gst-launch-1.0 -q multifilesrc location="$DATA/frames/%02d.jpg" start-index=0 stop-index=7 \
  caps="image/jpeg,framerate=2/1" ! jpegparse ! avimux ! filesink location="$OUT_DIR/clip.avi"

echo "demo: replaying through dttgradient ! dttmatch ! dttnms ! dttoverlay ! dttjson"
start=$(date +%s.%N)
gst-launch-1.0 -q filesrc location="$OUT_DIR/clip.avi" ! decodebin ! videoconvert ! video/x-raw,format=BGR ! \
  dttgradient model="$OUT_DIR/pin.dtt" ! dttmatch model="$OUT_DIR/pin.dtt" threshold=75 threads=2 refine=full ! \
  dttnms overlap=mask ! dttoverlay model="$OUT_DIR/pin.dtt" draw=contour+rbox+label ! \
  dttjson location="$OUT_DIR/detections.jsonl" ! videoconvert ! jpegenc ! avimux ! \
  filesink location="$OUT_DIR/annotated.avi"
end=$(date +%s.%N)

python3 - "$OUT_DIR/detections.jsonl" "$start" "$end" "$OUT_DIR" <<'PY'
import collections, json, sys
path, start, end, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
frames, per_object, per_frame = 0, collections.Counter(), []
with open(path) as f:
    for line in f:
        frames += 1
        objs = json.loads(line)["objects"]
        per_frame.append(len(objs))
        for o in objs:
            per_object[o["object"]] += 1
secs = end - start
names = ", ".join(f"{k}: {v}" for k, v in sorted(per_object.items())) or "none"
print(f"demo: {frames} frames in {secs:.2f} s ({frames / secs:.1f} fps including start-up), "
      f"{sum(per_object.values())} detections ({names})")
print("demo: detections per frame: " + " ".join(str(n) for n in per_frame))
print(f"demo: annotated video {out}/annotated.avi, detections {out}/detections.jsonl")
if frames == 0:
    sys.exit("demo: no frames came through the pipeline")
PY
