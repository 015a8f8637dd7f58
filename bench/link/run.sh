#!/usr/bin/env bash
# What the shared library costs: dtt-detect as built (engine in libgst-dtt-1.0.so) against the
# same objects linked statically into one program, and the Python module's detect() on the same
# frame and model, in alternating runs on the same machine (medians of the per-frame medians).
#   usage: bench/link/run.sh MODEL IMAGE [ROUNDS] [REPEAT]     (BUILD_DIR, default build)
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${BUILD_DIR:-build}
model=$1
image=$2
rounds=${3:-5}
repeat=${4:-21}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The static twin: dtt-detect's own link line with the shared engine swapped for its archives.
ninja -C "$build" tools/dtt-detect/dtt-detect gst-core/libdttcore.a gst-core/eval/libdtteval.a >/dev/null
link=$(cd "$build" && ninja -t commands tools/dtt-detect/dtt-detect | tail -n 1)
archives="-Wl,--whole-archive gst-core/libdttcore.a -Wl,--no-whole-archive gst-core/eval/libdtteval.a \
gst-core/render/libdttcamera.a gst-core/render/libdttrender.a -llinear -ltbb -lz -lassimp -lOSMesa"
static_link=$(sed "s| -o tools/dtt-detect/dtt-detect | -o $tmp/dtt-detect-static |; s| gst-core/libgst-dtt-1.0.so.0.1.0 | $archives |" <<<"$link")
(cd "$build" && eval "$static_link")
if ldd "$tmp/dtt-detect-static" | grep -q libgst-dtt; then echo "bench-link: the static twin still loads the library" >&2; exit 1; fi

median_total() {  # PROGRAM THREADS: dtt-detect's median total milliseconds over REPEAT runs
  "$1" --model "$model" --threads "$2" --repeat "$repeat" --threshold 80 "$image" 2>&1 >/dev/null |
    python3 -c 'import json, sys; print(json.loads(sys.stdin.read().strip().splitlines()[-1])["total"])'
}
py_total() {  # THREADS: gstdtt's detect() median milliseconds over REPEAT calls
  PYTHONPATH="$build/python" /usr/bin/python3 - "$model" "$image" "$1" "$repeat" <<'PY'
import statistics, sys, time
import gstdtt
model, frame = gstdtt.Model.load(sys.argv[1]), gstdtt.imread(sys.argv[2])
threads, repeat = int(sys.argv[3]), int(sys.argv[4])
times = []
for _ in range(repeat):
    t0 = time.perf_counter()
    model.detect(frame, threshold=80, threads=threads)
    times.append((time.perf_counter() - t0) * 1000)
print(statistics.median(times))
PY
}
for threads in 1 "$(nproc)"; do
  for r in $(seq "$rounds"); do
    echo "$threads static $(median_total "$tmp/dtt-detect-static" "$threads")"
    echo "$threads shared $(median_total "$build/tools/dtt-detect/dtt-detect" "$threads")"
    [ ! -d "$build/python" ] || echo "$threads python $(py_total "$threads")"
  done
done | python3 -c '
import collections, statistics, sys
d = collections.defaultdict(list)
for line in sys.stdin:
    th, kind, ms = line.split()
    d[(int(th), kind)].append(float(ms))
for th in sorted({k[0] for k in d}):
    s = statistics.median(d[(th, "static")])
    row = [f"threads {th}: static {s:.1f} ms"]
    for kind in ("shared", "python"):
        if (th, kind) in d:
            m = statistics.median(d[(th, kind)])
            row.append(f"{kind} {m:.1f} ms ({m / s:.3f}x)")
    n = len(d[(th, "static")])
    print(", ".join(row), f"[{n} rounds]")
'
