#!/bin/sh
# Writes an annotated video (MJPEG in AVI) and the detections as JSON lines.
#   usage: examples/annotate_and_json.sh MODEL VIDEO OUT.avi OUT.jsonl
set -eu
[ $# -eq 4 ] || { echo "usage: $0 MODEL VIDEO OUT.avi OUT.jsonl" >&2; exit 2; }
export GST_PLUGIN_PATH="${BUILD_DIR:-build}/plugins/dtt"
gst-launch-1.0 -q filesrc location="$2" ! decodebin ! videoconvert ! video/x-raw,format=BGR ! \
  dttdetect model="$1" threads=2 ! dttoverlay model="$1" draw-features=true ! \
  dttjson location="$4" ! videoconvert ! jpegenc ! avimux ! filesink location="$3"
