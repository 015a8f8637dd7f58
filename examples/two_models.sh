#!/bin/sh
# Two models on one stream: one dttgradient computes the maps once, a tee feeds two matchers
# that both reuse them (when both models were trained with the same pyramid parameters).
#   usage: examples/two_models.sh MODEL_A MODEL_B VIDEO
set -eu
[ $# -eq 3 ] || { echo "usage: $0 MODEL_A MODEL_B VIDEO" >&2; exit 2; }
export GST_PLUGIN_PATH="${BUILD_DIR:-build}/plugins/dtt"
gst-launch-1.0 -q filesrc location="$3" ! decodebin ! videoconvert ! video/x-raw,format=BGR ! \
  dttgradient model="$1" ! tee name=t \
  t. ! queue ! dttmatch model="$1" ! dttnms ! dttjson location=a.jsonl ! fakesink \
  t. ! queue ! dttmatch model="$2" ! dttnms ! dttjson location=b.jsonl ! fakesink
