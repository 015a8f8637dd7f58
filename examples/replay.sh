#!/bin/sh
# Replays a recorded file through the detector and prints one JSON line per frame.
#   usage: examples/replay.sh MODEL VIDEO   (BUILD_DIR as in demo.sh)
set -eu
[ $# -eq 2 ] || { echo "usage: $0 MODEL VIDEO" >&2; exit 2; }
export GST_PLUGIN_PATH="${BUILD_DIR:-build}/plugins/dtt"
gst-launch-1.0 -q filesrc location="$2" ! decodebin ! videoconvert ! \
  dttgradient model="$1" ! dttmatch model="$1" threshold=80 threads=2 ! dttnms ! \
  dttjson location=- ! fakesink
