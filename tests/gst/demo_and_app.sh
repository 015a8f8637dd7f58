#!/bin/sh
# Runs examples/demo.sh end to end, then the embedding app on the clip it recorded, and checks
# that both saw all 8 frames and found the pin.
#   usage: demo_and_app.sh SOURCE_ROOT BUILD_ROOT APP
set -eu
src=$1; build=$2; app=$3
out="$build/tests/gst/demo-out"
rm -rf "$out"
log=$(BUILD_DIR="$build" OUT_DIR="$out" "$src/examples/demo.sh")
echo "$log"
echo "$log" | grep -q "^demo: 8 frames in" || { echo "FAIL: demo did not report 8 frames" >&2; exit 1; }
echo "$log" | grep -q " 0 detections" && { echo "FAIL: demo found nothing" >&2; exit 1; }
[ -s "$out/annotated.avi" ] || { echo "FAIL: no annotated video" >&2; exit 1; }
[ "$(wc -l < "$out/detections.jsonl")" -eq 8 ] || { echo "FAIL: detections.jsonl does not have 8 lines" >&2; exit 1; }
applog=$(GST_PLUGIN_PATH="$build/plugins/dtt" GST_REGISTRY="$out/gst-registry.bin" "$app" "$out/pin.dtt" "$out/clip.avi")
echo "$applog" | tail -n 3
echo "$applog" | tail -n 1 | grep -q "^8 frames, [1-9][0-9]* detections" || { echo "FAIL: app summary" >&2; exit 1; }
