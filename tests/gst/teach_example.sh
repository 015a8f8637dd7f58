#!/bin/sh
# Runs examples/teach.sh in clip mode on VOT ball1 (learn frames 1-52, detect in 53-105) and
# checks what it reports: templates learnt, and held-out frames found at IoU >= 0.5.
#   usage: teach_example.sh SOURCE_ROOT BUILD_ROOT DATA_DIR
set -eu
src=$1; build=$2; data=${DTT_DATA:-$3}
out="$build/tests/gst/teach-out"
rm -rf "$out"
seq="$data/vot/ball1"
[ -f "$seq/groundtruth.txt" ] || { echo "FAIL: $seq/groundtruth.txt missing (set DTT_DATA)" >&2; exit 1; }
log=$(BUILD_DIR="$build" "$src/examples/teach.sh" clip ball "$out/ball.dtt" "$seq/imgs/%08d.jpg" \
  "$seq/groundtruth.txt" "$out")
echo "$log"
echo "$log" | grep -Eq "^teach: [1-9][0-9]* templates learnt" || { echo "FAIL: nothing learnt" >&2; exit 1; }
[ -s "$out/annotated.avi" ] || { echo "FAIL: no annotated video" >&2; exit 1; }
[ "$(wc -l < "$out/detections.jsonl")" -eq 53 ] || { echo "FAIL: detections.jsonl must hold frames 53-105" >&2; exit 1; }
hits=$(echo "$log" | sed -n 's/.* \([0-9]*\) at IoU >= 0.5.*/\1/p')
# The floor of the VOT replay tests: far above chance (well under 1 %), here 20 % of 53 frames.
[ "${hits:-0}" -ge 11 ] || { echo "FAIL: only ${hits:-0} held-out frames at IoU >= 0.5" >&2; exit 1; }
