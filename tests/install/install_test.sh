#!/usr/bin/env bash
# Installs the build into a temporary prefix (a DESTDIR stage: the .pc files and the installed
# programs' rpaths are relative, so the staged tree is a working prefix) and checks it as a new
# user would: the files are there, the libraries export the dtt API only, examples/app builds
# out of tree against the installed pkg-config files alone, and runs on the demo clip with the
# installed plugin and tools; nothing from the build tree is on any path.
#   usage: install_test.sh SOURCE_ROOT BUILD_ROOT
set -euo pipefail
src=$(cd "$1" && pwd)
build=$(cd "$2" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "install-test: FAIL: $*" >&2; exit 1; }

option() {  # a build option's value, from meson's introspection
  meson introspect "$build" --buildoptions | python3 -c '
import json, sys
print(next(o["value"] for o in json.load(sys.stdin) if o["name"] == sys.argv[1]))' "$1"
}
prefix=$(option prefix)
libdir=$(option libdir)
case "$libdir" in /*) ;; *) libdir="$prefix/$libdir" ;; esac
DESTDIR="$tmp/stage" meson install -C "$build" --no-rebuild --quiet
root="$tmp/stage$prefix"
lib="$tmp/stage$libdir"
echo "install-test: installed into $root"

for f in "$lib/libgst-dtt-1.0.so.0" "$lib/libgst-dtt-meta-1.0.so.0" "$lib/libgst-dtt-1.0.so" \
         "$lib/pkgconfig/gst-dtt-1.0.pc" "$lib/pkgconfig/gst-dtt-meta-1.0.pc" "$lib/gstreamer-1.0/libgstdtt.so" \
         "$root/include/gst-dtt-1.0/dtt/matcher.hpp" "$root/include/gst-dtt-1.0/dtt/learn/dtt_train.hpp" \
         "$root/include/gst-dtt-1.0/dtt/eval.hpp" "$root/include/gst-dtt-1.0/dtt/gst/detection_meta.h" \
         "$root/bin/dtt-train" "$root/bin/dtt-detect" "$root/bin/dtt-eval"; do
  [ -e "$f" ] || fail "$f was not installed"
done
[ ! -e "$root/include/gst-dtt-1.0/dtt/simd.hpp" ] || fail "the internal dtt/simd.hpp was installed"
for l in libgst-dtt-1.0 libgst-dtt-meta-1.0; do
  soname=$(readelf -d "$lib/$l.so" | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p')
  [ "$soname" = "$l.so.0" ] || fail "$l.so has soname '$soname', not $l.so.0"
done
# Only the public API is exported: the dtt namespace (and the C API dtt_*), nothing of OpenCV,
# liblinear or the standard library's inline code.
exported=$(nm -DC --defined-only "$lib/libgst-dtt-1.0.so" | cut -d' ' -f3-)
grep -q '^dtt::Matcher::match' <<<"$exported" || fail "libgst-dtt-1.0 does not export dtt::Matcher::match"
stray=$(echo "$exported" | grep -v -E '^(dtt::|typeinfo (name )?for dtt::|vtable for dtt::|non-virtual thunk to dtt::)' || true)
[ -z "$stray" ] || fail "libgst-dtt-1.0 exports symbols outside dtt: $(echo "$stray" | head -5)"
internal=$(grep -E 'dtt::simd::|::detail::|plotPrCurves|PlotCurve' <<<"$exported" || true)
[ -z "$internal" ] || fail "libgst-dtt-1.0 exports internals (SIMD kernels, detail, plots): $(echo "$internal" | head -5)"
# Standard-library template code over dtt types ("dtt::X* std::...(...)"): gst-dtt.map's local list.
std_inst=$(grep -E '^[^(]* std::' <<<"$exported" || true)
[ -z "$std_inst" ] || fail "libgst-dtt-1.0 exports standard-library instantiations (add their mangled names to gst-core/gst-dtt.map's local list): $(echo "$std_inst" | head -3)"
meta_exported=$(nm -DC --defined-only "$lib/libgst-dtt-meta-1.0.so" | cut -d' ' -f3-)
grep -q '^dtt_buffer_get_detections$' <<<"$meta_exported" || fail "libgst-dtt-meta-1.0 lacks dtt_buffer_get_detections"
stray=$(echo "$meta_exported" | grep -v -E '^(dtt_|dtt::gst::)' || true)
[ -z "$stray" ] || fail "libgst-dtt-meta-1.0 exports more than its API: $(echo "$stray" | head -5)"
echo "install-test: sonames and exported symbols OK ($(echo "$exported" | wc -l) + $(echo "$meta_exported" | wc -l))"

# Nothing of the build tree on any path from here on.
unset GST_PLUGIN_PATH LD_LIBRARY_PATH PYTHONPATH
export PKG_CONFIG_PATH="$lib/pkgconfig"
export GST_PLUGIN_PATH="$lib/gstreamer-1.0"
export GST_REGISTRY="$tmp/registry.bin"
inc=$(pkg-config --cflags-only-I gst-dtt-meta-1.0 | tr ' ' '\n' | sed -n 's/^-I\(.*gst-dtt-1.0\)$/\1/p' | head -n 1)
[ -n "$inc" ] && [ "$(realpath "$inc")" = "$(realpath "$root/include/gst-dtt-1.0")" ] ||
  fail "pkg-config gives headers at '$inc', not the staged $root/include/gst-dtt-1.0"
resolved() {  # where the dynamic loader finds library $2 for program $1
  local p
  p=$(ldd "$1" | sed -n "s/^[[:space:]]*$2 => \(.*\) (0x.*/\1/p")
  [ -n "$p" ] && realpath "$p"
}
for l in libgst-dtt-1.0.so.0 libgst-dtt-meta-1.0.so.0; do
  [ "$(resolved "$lib/gstreamer-1.0/libgstdtt.so" $l)" = "$(realpath "$lib/$l")" ] ||
    fail "the installed plugin does not load the installed $l: $(ldd "$lib/gstreamer-1.0/libgstdtt.so" | grep dtt)"
done
[ "$(resolved "$root/bin/dtt-train" libgst-dtt-1.0.so.0)" = "$(realpath "$lib/libgst-dtt-1.0.so.0")" ] ||
  fail "the installed dtt-train does not load the installed libgst-dtt-1.0: $(ldd "$root/bin/dtt-train" | grep dtt)"
if grep -q "$build" <<<"$(ldd "$root/bin/dtt-train" "$lib/gstreamer-1.0/libgstdtt.so")"; then
  fail "an installed program loads a library from the build tree"
fi

# examples/app, out of tree: a copy of its folder alone, built by its own meson.build.
cp -r "$src/examples/app" "$tmp/app-src"
meson setup "$tmp/app-build" "$tmp/app-src" >"$tmp/app-setup.log" 2>&1 || { cat "$tmp/app-setup.log"; fail "examples/app does not configure"; }
ninja -C "$tmp/app-build" >"$tmp/app-build.log" 2>&1 || { cat "$tmp/app-build.log"; fail "examples/app does not build"; }
if grep -q -i "warning" "$tmp/app-build.log"; then cat "$tmp/app-build.log"; fail "examples/app builds with warnings"; fi
echo "install-test: examples/app built out of tree against the installed pkg-config files"

# The demo's job with the installed tools and plugin: learn the pin, record the clip, replay it
# through the app.
data="$src/examples/data/pin"
"$root/bin/dtt-train" --image "$data/train.png" --auto-mask --name pin --rotations 0:355:5 --scales 0.8:1.2:0.1 \
  --output "$tmp/pin.dtt" 2>"$tmp/train.log" || { cat "$tmp/train.log"; fail "the installed dtt-train failed"; }
gst-launch-1.0 -q multifilesrc location="$data/frames/%02d.jpg" start-index=0 stop-index=7 \
  caps="image/jpeg,framerate=2/1" ! jpegparse ! avimux ! filesink location="$tmp/clip.avi"
gst-inspect-1.0 dtt >"$tmp/inspect.txt" 2>&1 || { cat "$tmp/inspect.txt"; fail "gst-inspect-1.0 dtt failed"; }
grep -q "$(realpath "$lib/gstreamer-1.0/libgstdtt.so")\|$lib/gstreamer-1.0/libgstdtt.so" "$tmp/inspect.txt" ||
  fail "gst-inspect-1.0 dtt does not load the installed plugin: $(grep -i filename "$tmp/inspect.txt")"
# An app built against a prefix outside the loader's paths finds the libraries as any such app does.
LD_LIBRARY_PATH="$lib" "$tmp/app-build/dtt-example-app" "$tmp/pin.dtt" "$tmp/clip.avi" >"$tmp/app.out" 2>&1 || { cat "$tmp/app.out"; fail "the app failed"; }
tail -n 1 "$tmp/app.out"
python3 - "$tmp/app.out" <<'PY' || fail "the app's output is not what the demo gives"
import re, sys
lines = open(sys.argv[1]).read().splitlines()
m = re.match(r"(\d+) frames, (\d+) detections", lines[-1])
assert m, lines[-1]
frames, dets = int(m.group(1)), int(m.group(2))
assert frames == 8, f"{frames} frames, not 8"
assert dets >= frames, f"{dets} detections in {frames} frames: the pin is in every frame"
assert sum(" pin " in l for l in lines) == dets
PY
first=$(sed -n 's/^frame 0: pin [0-9.]*% box \([0-9]*\),\([0-9]*\) .*/\1 \2/p' "$tmp/app.out" | head -n 1)
[ -n "$first" ] || fail "no pin in frame 0"
# The engine example on the first frame finds the pin where the pipeline did.
LD_LIBRARY_PATH="$lib" "$tmp/app-build/dtt-engine-example" "$tmp/pin.dtt" "$data/frames/00.jpg" >"$tmp/engine.out" 2>"$tmp/engine.err" ||
  { cat "$tmp/engine.err"; fail "the engine example failed"; }
python3 - "$tmp/engine.out" $first <<'PY' || fail "the engine example does not find the pin where the pipeline does"
import json, sys
recs = [json.loads(l) for l in open(sys.argv[1])]
x, y = int(sys.argv[2]), int(sys.argv[3])
assert any(r["object"] == "pin" and abs(r["box"][0] - x) <= 3 and abs(r["box"][1] - y) <= 3 for r in recs), recs
PY
# The README's "Use it from C++" snippet and its build line, as they stand, on frame 0.
mkdir "$tmp/readme"
python3 "$src/tests/docs/snippet.py" "$src/README.md" cpp >"$tmp/readme/detect.cpp"
python3 "$src/tests/docs/snippet.py" "$src/README.md" cpp-build >"$tmp/readme/build.sh"
cp "$tmp/pin.dtt" "$tmp/readme/pin.dtt"
cp "$data/frames/00.jpg" "$tmp/readme/frame.jpg"
(cd "$tmp/readme" && LD_LIBRARY_PATH="$lib" bash -euo pipefail build.sh >out.jsonl 2>err.log) ||
  { cat "$tmp/readme/err.log"; fail "the README's C++ snippet does not build or run"; }
python3 - "$tmp/readme/out.jsonl" $first <<'PY' || fail "the README's C++ snippet does not find the pin"
import json, sys
recs = [json.loads(l) for l in open(sys.argv[1])]
x, y = int(sys.argv[2]), int(sys.argv[3])
assert any(r["object"] == "pin" and abs(r["box"][0] - x) <= 3 and abs(r["box"][1] - y) <= 3 for r in recs), recs
PY
echo "install-test: the README's C++ snippet builds with pkg-config and finds the pin ($(wc -l <"$tmp/readme/out.jsonl") detections)"
# The Python module, from the staged site folder, running the README's Python snippet.
site=$(find "$tmp/stage" -name 'gstdtt*.so' -printf '%h\n' | head -n 1)
if meson introspect "$build" --installed | grep -q 'gstdtt\.cpython'; then
  [ -n "$site" ] || fail "the build has the Python module but meson install did not install it"
  case "$site" in "$root"/lib/python3*/dist-packages | "$root"/lib/python3*/site-packages) ;;
    *) fail "the Python module went to $site, not a site folder under the prefix" ;; esac
  mkdir "$tmp/py" && ln -s "$src/examples" "$tmp/py/examples"
  python3 "$src/tests/docs/snippet.py" "$src/README.md" python >"$tmp/py/snippet.py"
  (cd "$tmp/py" && PYTHONPATH="$site" /usr/bin/python3 snippet.py >out.txt 2>&1) ||
    { cat "$tmp/py/out.txt"; fail "the README's Python snippet failed with the installed module"; }
  grep -q "^pin " "$tmp/py/out.txt" || { cat "$tmp/py/out.txt"; fail "the README's Python snippet found no pin"; }
  PYTHONPATH="$site" /usr/bin/python3 -c 'import gstdtt, sys; sys.exit(gstdtt.__file__.startswith(sys.argv[1]) is False)' "$site" ||
    fail "python imported gstdtt from elsewhere than $site"
  echo "install-test: the installed Python module runs the README's Python snippet ($(grep -c '^pin ' "$tmp/py/out.txt") pins)"
else
  echo "install-test: no Python module in this build (-Dpython=disabled or no pybind11)"
fi
echo "install-test: the installed tools, plugin and libraries ran the demo's job (app: $(tail -n 1 "$tmp/app.out"))"
