#!/bin/sh
# Live camera (documented, not run by the tests). The leaky queue keeps only the newest frame
# in front of the heavy elements, so a slow frame drops older ones instead of adding latency.
#   usage: examples/live_camera.sh MODEL [/dev/video0]
set -eu
[ $# -ge 1 ] || { echo "usage: $0 MODEL [DEVICE]" >&2; exit 2; }
export GST_PLUGIN_PATH="${BUILD_DIR:-build}/plugins/dtt"
gst-launch-1.0 v4l2src device="${2:-/dev/video0}" ! videoconvert ! video/x-raw,format=BGR ! \
  queue leaky=downstream max-size-buffers=1 max-size-bytes=0 max-size-time=0 ! \
  dttgradient model="$1" ! dttmatch model="$1" threads=2 ! dttnms ! dttoverlay model="$1" ! \
  videoconvert ! autovideosink sync=false
