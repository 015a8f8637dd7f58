#!/bin/sh
# Runs examples/multi_camera.sh with 2 streams of 30 frames against its own mosquitto and checks
# the subscriber's summary: every stream's 30 messages, in sequence, with detections.
#   usage: multi_camera_example.sh SOURCE_ROOT BUILD_ROOT
set -eu
src=$1; build=$2
out="$build/tests/gst/multi-camera-out"
rm -rf "$out"
log=$(N=2 FRAMES=30 BUILD_DIR="$build" OUT_DIR="$out" sh "$src/examples/multi_camera.sh")
echo "$log"
for cam in cam0 cam1; do
  echo "$log" | grep -Eq "^multi_camera: $cam: 30 messages \(seq 0-29, 0 missing\), [1-9][0-9]* frames with detections" ||
    { echo "FAIL: $cam's 30 messages did not all arrive, or carry no detections" >&2; exit 1; }
done
echo "$log" | grep -q "^multi_camera: 60 messages from 2 of 2 streams" || { echo "FAIL: summary" >&2; exit 1; }
# A bad stream count is refused with a message, not run.
if N=x BUILD_DIR="$build" OUT_DIR="$out" sh "$src/examples/multi_camera.sh" 2>"$out/bad.txt"; then
  echo "FAIL: N=x was accepted" >&2; exit 1
fi
grep -q "N must be a number" "$out/bad.txt" || { echo "FAIL: no message for N=x" >&2; cat "$out/bad.txt" >&2; exit 1; }
echo "multi_camera example: OK"
