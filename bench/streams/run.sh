#!/bin/sh
# bench/streams: N = 1, 2, 4 replayed streams on one machine, each the full pipeline
# (decode ! dttgradient ! dttmatch threads=1 ! dttnms ! dttpublish) to one mosquitto broker.
# Learns the pin (as the demo does), loops the bundled frames into a clip of FRAMES frames, and
# runs bench/streams/streams.py. Needs a build (BUILD_DIR, default build).
#   FRAMES   frames per stream (default 600)
#   STREAMS  stream counts (default 1,2,4)
#   REPEATS  runs per count, median reported (default 3)
#   PIN=1    pin stream k to core k mod cores (taskset), one core a stream
#   OUT_DIR  where the clip, the model and streams.json go (default out/streams)
set -eu
cd "$(dirname "$0")/../.."
BUILD_DIR=${BUILD_DIR:-build}
OUT_DIR=${OUT_DIR:-out/streams}
FRAMES=${FRAMES:-600}
DATA=examples/data/pin
mkdir -p "$OUT_DIR"
export GST_PLUGIN_PATH="$BUILD_DIR/plugins/dtt"
export GST_REGISTRY="$OUT_DIR/gst-registry.bin"
"$BUILD_DIR/tools/dtt-train/dtt-train" --image "$DATA/train.png" --auto-mask --name pin --rotations 0:355:5 \
  --scales 0.8:1.2:0.1 --output "$OUT_DIR/pin.dtt" --overwrite 2>"$OUT_DIR/train.log" ||
  { cat "$OUT_DIR/train.log" >&2; exit 1; }
tail -n 1 "$OUT_DIR/train.log"
gst-launch-1.0 -q multifilesrc location="$DATA/frames/%02d.jpg" loop=true num-buffers="$FRAMES" \
  caps="image/jpeg,framerate=30/1" ! jpegparse ! avimux ! filesink location="$OUT_DIR/clip.avi"
echo "streams: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
exec python3 bench/streams/streams.py --clip "$OUT_DIR/clip.avi" --frames "$FRAMES" --model "$OUT_DIR/pin.dtt" \
  --streams "${STREAMS:-1,2,4}" --repeats "${REPEATS:-3}" --json "$OUT_DIR/streams.json" \
  $([ "${PIN:-0}" = 1 ] && echo --pin)
