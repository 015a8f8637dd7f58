#!/bin/sh
# Teach a new object from a camera or a clip in one minute (online learning, issue 13).
#
# Camera: one pipeline. dttlearn learns from each frame (behind a leaky queue: a slow frame drops
# older ones rather than slowing the camera), and a dttmatch after it watches the model file, so
# the object is detected while it is being learnt; dttoverlay draws the learning region, the
# live template count and the detections.
#   examples/teach.sh camera OBJECT MODEL X,Y,W,H [DEVICE]
#     hold the object inside the rectangle and turn it; quit with Ctrl-C (the model is saved
#     every 10 templates, and at the end).
#
# Clip: learn from the first half, detect in the second half, which the model never saw.
#   examples/teach.sh clip OBJECT MODEL SOURCE REGIONS [OUT_DIR]
#     SOURCE   a video file, or an image sequence pattern (frames/%08d.jpg, numbered from 1)
#     REGIONS  the object's region per frame (x,y,w,h or a polygon per line; VOT groundtruth.txt
#              works as is), "auto" for an object on a uniform background, or X,Y,W,H for a
#              fixed rectangle
#   Writes OUT_DIR/annotated.avi (the whole clip: learning, then detections) and
#   OUT_DIR/detections.jsonl (the second half). On the VOT sequence the tests use:
#     examples/teach.sh clip ball out/teach/ball.dtt ../shared/data/vot/ball1/imgs/%08d.jpg \
#         ../shared/data/vot/ball1/groundtruth.txt
#
#   BUILD_DIR  meson build folder (default: build)
set -eu
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
PLUGIN_DIR="$BUILD_DIR/plugins/dtt"
[ -e "$PLUGIN_DIR/libgstdtt.so" ] || {
  echo "teach: $PLUGIN_DIR/libgstdtt.so not found; build first (meson setup $BUILD_DIR && ninja -C $BUILD_DIR)" >&2
  exit 1
}
export GST_PLUGIN_PATH="$PLUGIN_DIR"
usage() { sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
[ $# -ge 1 ] || usage
mode=$1
shift

# The dttlearn properties that say where the object is, from REGIONS.
region_props() {
  case "$1" in
    auto) echo "region-source=auto" ;;
    *[0-9],*[0-9],*[0-9],*[0-9])
      if [ -f "$1" ]; then echo "region-source=file regions=$1"; else echo "region-source=rect rect=$1"; fi ;;
    *)
      [ -f "$1" ] || { echo "teach: regions file $1 not found" >&2; exit 1; }
      echo "region-source=file regions=$1" ;;
  esac
}

case "$mode" in
  camera)
    [ $# -ge 3 ] || usage
    object=$1 model=$2 rect=$3 device=${4:-/dev/video0}
    # dttlearn first, so that the overlay sees both what it learns and what dttmatch finds.
    gst-launch-1.0 -e v4l2src device="$device" ! videoconvert ! video/x-raw,format=BGR ! \
      queue leaky=downstream max-size-buffers=1 max-size-bytes=0 max-size-time=0 ! \
      dttlearn object="$object" model="$model" region-source=rect rect="$rect" ! \
      dttgradient ! dttmatch model="$model" watch-model=true threshold=80 ! dttnms ! dttoverlay ! \
      videoconvert ! autovideosink sync=false
    ;;
  clip)
    [ $# -ge 4 ] || usage
    object=$1 model=$2 source=$3 regions=$4 out=${5:-out/teach}
    mkdir -p "$out" "$(dirname "$model")"
    props=$(region_props "$regions")
    # The frame count: an image sequence's files, else the clip's decoded frames.
    case "$source" in
      *%*)
        dir=$(dirname "$source")
        frames=$(find "$dir" -maxdepth 1 -type f | wc -l)
        src="multifilesrc location=$source start-index=1 stop-index=$frames caps=image/jpeg,framerate=30/1 ! jpegdec"
        ;;
      *)
        [ -f "$source" ] || { echo "teach: $source not found" >&2; exit 1; }
        # Counted by decoding once (fast next to learning; no extra package needed).
        frames=$(gst-launch-1.0 -v filesrc location="$source" ! decodebin ! video/x-raw ! \
          fakesink silent=false 2>/dev/null | grep -c "last-message = chain" || true)
        src="filesrc location=$source ! decodebin"
        ;;
    esac
    [ "$frames" -ge 2 ] || { echo "teach: could not count the frames of $source" >&2; exit 1; }
    half=$((frames / 2))
    rm -f "$model"
    echo "teach: learning '$object' from frames 1-$half of $frames ($props)"
    gst-launch-1.0 -m $src ! videoconvert ! \
      dttlearn object="$object" model="$model" learn-frames=$half $props ! fakesink sync=false > "$out/learn.log"
    echo "teach: $(grep -c dttlearn-template "$out/learn.log") templates learnt into $model"
    echo "teach: detecting in frames $((half + 1))-$frames, writing $out/annotated.avi"
    # One pass over the whole clip, so the annotated video shows both halves; the JSON lines
    # keep the second half, which the model never saw.
    gst-launch-1.0 -q $src ! videoconvert ! video/x-raw,format=BGR ! \
      dttgradient model="$model" ! dttmatch model="$model" threshold=75 max-detections=1 ! \
      dttnms mode=across-objects ! dttoverlay ! dttjson location="$out/all.jsonl" ! videoconvert ! \
      jpegenc ! avimux ! filesink location="$out/annotated.avi"
    python3 - "$out/all.jsonl" "$half" "$out/detections.jsonl" "$regions" <<'PY'
import json, math, os, sys
src, half, dst, regions = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
truth = []
if os.path.isfile(regions):  # boxes of the regions file, to score the held-out frames
    for line in open(regions):
        v = [float(x) for x in line.replace(",", " ").split()]
        if len(v) == 4:
            v = [v[0], v[1], v[0] + v[2], v[1] + v[3]]
        xs, ys = v[0::2], v[1::2]
        ok = v and all(math.isfinite(x) for x in v) and max(xs) > min(xs)
        truth.append((min(xs), min(ys), max(xs), max(ys)) if ok else None)
def iou(a, b):
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    i = max(0, w) * max(0, h)
    return i / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i)
frames = found = hits = 0
with open(src) as f, open(dst, "w") as o:
    for line in f:
        j = json.loads(line)
        if j["frame"] < half:
            continue
        o.write(line)
        frames += 1
        found += bool(j["objects"])
        t = truth[j["frame"]] if j["frame"] < len(truth) else None
        if j["objects"] and t:
            x, y, w, h = j["objects"][0]["box"]
            hits += iou((x, y, x + w, y + h), t) >= 0.5
print(f"teach: {found} of {frames} held-out frames with a detection" +
      (f", {hits} at IoU >= 0.5 with the regions" if truth else "") + f"; detections in {dst}")
PY
    ;;
  *) usage ;;
esac
