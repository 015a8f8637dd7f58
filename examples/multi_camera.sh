#!/bin/sh
# Several cameras, one broker: N replayed clips, one pipeline each (decode ! dttdetect !
# dttpublish stream-id=camK), all publishing to one MQTT broker, and a subscriber that prints a
# summary per stream (messages, sequence gaps, frames with detections, detections per object).
# bench/fleet measures the broker's latency; bench/streams the throughput.
#   N          number of streams (default 3)
#   FRAMES     frames per clip (default 90: the bundled pin frames, looped, at 30 fps)
#   BROKER     HOST:PORT of a broker to use; default: a mosquitto of its own on a free loopback port
#   LIVE=1     replay at the clip's frame rate (as cameras would) instead of as fast as possible
#   BUILD_DIR  meson build folder (default: build); OUT_DIR where things go (default: out/multi_camera)
set -eu
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
OUT_DIR=${OUT_DIR:-out/multi_camera}
N=${N:-3}
FRAMES=${FRAMES:-90}
DATA=examples/data/pin
case "$N" in ''|*[!0-9]*) echo "multi_camera: N must be a number, not '$N'" >&2; exit 2;; esac
[ "$N" -ge 1 ] || { echo "multi_camera: N must be at least 1" >&2; exit 2; }
case "$FRAMES" in ''|*[!0-9]*|0) echo "multi_camera: FRAMES must be a positive number, not '$FRAMES'" >&2; exit 2;; esac
for cmd in gst-launch-1.0 mosquitto_sub python3; do
  command -v "$cmd" >/dev/null || { echo "multi_camera: $cmd not found (Debian: gstreamer1.0-tools, mosquitto-clients, python3)" >&2; exit 1; }
done
mkdir -p "$OUT_DIR"
export GST_PLUGIN_PATH="$BUILD_DIR/plugins/dtt"
export GST_REGISTRY="$OUT_DIR/gst-registry.bin"

pids=""
cleanup() { for p in $pids; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT INT TERM

if [ -z "${BROKER:-}" ]; then
  MOSQUITTO=$(command -v mosquitto || echo /usr/sbin/mosquitto)
  [ -x "$MOSQUITTO" ] || { echo "multi_camera: no broker: install mosquitto or set BROKER=HOST:PORT" >&2; exit 1; }
  PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  printf 'listener %s 127.0.0.1\nallow_anonymous true\n' "$PORT" >"$OUT_DIR/mosquitto.conf"
  "$MOSQUITTO" -c "$OUT_DIR/mosquitto.conf" >"$OUT_DIR/mosquitto.log" 2>&1 &
  pids="$pids $!"
  BROKER=127.0.0.1:$PORT
  for _ in $(seq 50); do python3 -c "import socket; socket.create_connection(('127.0.0.1', $PORT), 0.1)" 2>/dev/null && break; sleep 0.1; done
  echo "multi_camera: started mosquitto on $BROKER"
fi
case "$BROKER" in
  *:*) HOST=${BROKER%:*}; PORT=${BROKER##*:} ;;
  *) HOST=$BROKER; PORT=1883 ;;
esac

"$BUILD_DIR/tools/dtt-train/dtt-train" --image "$DATA/train.png" --auto-mask --name pin --rotations 0:355:5 \
  --scales 0.8:1.2:0.1 --output "$OUT_DIR/pin.dtt" --overwrite 2>"$OUT_DIR/train.log" ||
  { cat "$OUT_DIR/train.log" >&2; exit 1; }
gst-launch-1.0 -q multifilesrc location="$DATA/frames/%02d.jpg" loop=true num-buffers="$FRAMES" \
  caps="image/jpeg,framerate=30/1" ! jpegparse ! avimux ! filesink location="$OUT_DIR/clip.avi"

# The subscriber first, so that it sees every message; it ends after N*FRAMES of them (or 60 s
# without one).
mosquitto_sub -h "$HOST" -p "$PORT" -q 1 -t 'dtt/+/detections' -F '%t %p' -C $((N * FRAMES)) -W 60 \
  >"$OUT_DIR/messages.txt" &
sub=$!
sleep 0.5

SYNC=false
[ "${LIVE:-0}" = 1 ] && SYNC=true
echo "multi_camera: $N streams of $FRAMES frames to $BROKER"
k=0
cams=""
while [ "$k" -lt "$N" ]; do
  gst-launch-1.0 -q filesrc location="$OUT_DIR/clip.avi" ! decodebin ! videoconvert ! video/x-raw,format=BGR ! \
    dttdetect model="$OUT_DIR/pin.dtt" threshold=75 threads=1 ! \
    dttpublish address="$BROKER" stream-id=cam$k qos=1 ! fakesink sync=$SYNC >"$OUT_DIR/cam$k.log" 2>&1 &
  cams="$cams $!"
  k=$((k + 1))
done
failed=0
k=0
for p in $cams; do
  wait "$p" || { echo "multi_camera: stream cam$k failed:" >&2; cat "$OUT_DIR/cam$k.log" >&2; failed=1; }
  k=$((k + 1))
done
wait "$sub" || true
[ "$failed" = 0 ] || exit 1

python3 - "$OUT_DIR/messages.txt" "$N" "$FRAMES" <<'PY'
import collections, json, sys
path, n, frames = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
streams = collections.defaultdict(lambda: {"seqs": [], "with": 0, "objects": collections.Counter()})
with open(path) as f:
    for line in f:
        topic, payload = line.rstrip("\n").split(" ", 1)
        m = json.loads(payload)
        s = streams[m["stream"]]
        s["seqs"].append(m["seq"])
        s["with"] += bool(m["objects"])
        s["objects"].update(o["object"] for o in m["objects"])
bad = 0
for name in sorted(streams):
    s = streams[name]
    seqs = sorted(set(s["seqs"]))
    gaps = (seqs[-1] + 1 - len(seqs)) if seqs else 0
    objs = ", ".join(f"{k}: {v}" for k, v in sorted(s["objects"].items())) or "none"
    print(f"multi_camera: {name}: {len(s['seqs'])} messages (seq {seqs[0]}-{seqs[-1]}, {gaps} missing), "
          f"{s['with']} frames with detections, detections {objs}")
    bad += len(seqs) != frames
missing = [f"cam{k}" for k in range(n) if f"cam{k}" not in streams]
for name in missing:
    print(f"multi_camera: {name}: no messages")
total = sum(len(s["seqs"]) for s in streams.values())
print(f"multi_camera: {total} messages from {len(streams)} of {n} streams")
if missing or bad:
    sys.exit("multi_camera: some streams' messages did not all arrive")
PY
