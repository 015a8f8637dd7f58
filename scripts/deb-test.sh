#!/usr/bin/env bash
# Builds the Debian packages (debian/) from a clean copy of the tree, runs lintian on them,
# installs them, tests the installed packages with no build tree anywhere (gst-inspect-1.0 dtt,
# the tools' --help, the Python module, a program built against the -dev package, and the demo:
# learn the bundled pin with the installed dtt-train, replay the bundled clip through the
# installed plugin with gst-launch-1.0, check the JSON lines hold detections), then purges what
# it installed again. Runs as root (CI) or with sudo; prints how long each step took.
#
#   usage: scripts/deb-test.sh [--worktree]
#     (default)   package the committed tree (git archive HEAD)
#     --worktree  package the working tree as it is: tracked and untracked files that git does
#                 not ignore, uncommitted changes included
#   DEB_TEST_OUT=DIR         keep the .deb, .changes, .buildinfo and the logs in DIR
#                            (default: a temporary folder, removed at the end)
#   DEB_TEST_PROFILES=LIST   build profiles, comma-separated (default: nopython when the tree has
#                            no python/meson.build, so that python3-gstdtt is left out)
#   DEB_TEST_INSTALL_DEPS=0  fail on missing build or test dependencies instead of installing
#                            them (apt-get; they stay installed, as scripts/setup.sh leaves them)
#   DEB_TEST_DDEBS=1         also build the -dbgsym packages (default: noddebs, no debug info)
#
# The source tree is never written to. The packages are purged at the end, with whatever
# dependencies installing them brought in, even when a step fails: other tests load the plugin
# from the build tree, and a system copy of it must not linger.
set -euo pipefail

usage() { sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
MODE="head"
case "${1:-}" in
  "") ;;
  --worktree) MODE=worktree ;;
  -h|--help) usage ;;
  *) echo "deb-test: unknown argument $1" >&2; usage ;;
esac

ROOT=$(cd "$(dirname "$0")/.." && pwd)
# Debian's own tools and interpreter only: a python3 earlier on PATH (pyenv, /usr/local) would
# build the module for the wrong Python and install it in the wrong place.
export PATH=/usr/sbin:/usr/bin:/sbin:/bin
APT=(env DEBIAN_FRONTEND=noninteractive apt-get -y -q -o Dpkg::Use-Pty=0)
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "deb-test: not root and no sudo" >&2; exit 1; }
  APT=(sudo "${APT[@]}")
fi

# Everything happens in WORK: gst-dtt/ (the copy that is built, removed before the tests), the
# packages beside it, and test/ (the tests' working folder).
WORK=$(mktemp -d /tmp/gst-dtt-deb.XXXXXX)
chmod 755 "$WORK"  # apt's sandbox user reads the .deb files from here
SRC="$WORK/gst-dtt"
PKGS=(gstreamer1.0-dtt libgst-dtt-1.0-0 libgst-dtt-1.0-dev gst-dtt-tools python3-gstdtt)
BEFORE="$WORK/packages-before.txt"
INSTALLED=0

STEPS=()
step_start=0
step() {  # step NAME: ends the step before (if any) and starts NAME
  local now
  now=$(date +%s.%N)
  if [ -n "${step_name:-}" ]; then
    STEPS+=("$(awk -v n="$step_name" -v a="$step_start" -v b="$now" 'BEGIN { printf "%-34s %7.1f s", n, b - a }')")
  fi
  step_name=${1:-}
  step_start=$now
  [ -z "$step_name" ] || echo "=== deb-test: $step_name"
}
t0=$(date +%s.%N)

installed_packages() {
  dpkg-query -W -f='${db:Status-Abbrev} ${binary:Package}\n' | awk '$1 ~ /^i/ {print $2}' | sort
}

cleanup() {
  local rc=$?
  set +e
  if [ "$INSTALLED" = 1 ]; then
    step "purge the installed packages"
    # Ours, and whatever came in with them (their dependencies that were not installed before).
    local purge
    purge=$(comm -13 "$BEFORE" <(installed_packages))
    for p in "${PKGS[@]}"; do
      dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^[ih]' && purge+=$'\n'"$p"
    done
    local -a purge_list
    mapfile -t purge_list < <(echo "$purge" | sed '/^$/d' | sort -u)
    if [ ${#purge_list[@]} -gt 0 ]; then
      echo "deb-test: purging: ${purge_list[*]}"
      "${APT[@]}" purge "${purge_list[@]}" >/dev/null || { echo "deb-test: purge failed" >&2; rc=1; }
    fi
    for p in "${PKGS[@]}"; do
      if dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^[ihc]'; then
        echo "deb-test: $p is still installed" >&2
        rc=1
      fi
    done
    [ ! -e /usr/lib/"$(dpkg-architecture -qDEB_HOST_MULTIARCH)"/gstreamer-1.0/libgstdtt.so ] ||
      { echo "deb-test: the system plugin is still there" >&2; rc=1; }
  fi
  step
  if [ -n "${DEB_TEST_OUT:-}" ]; then
    mkdir -p "$DEB_TEST_OUT"
    cp -f "$WORK"/*.deb "$WORK"/*.changes "$WORK"/*.buildinfo "$WORK"/*.log "$DEB_TEST_OUT"/ 2>/dev/null
    echo "deb-test: packages and logs in $DEB_TEST_OUT"
  fi
  rm -rf "$WORK"
  echo "=== deb-test: timings"
  printf '%s\n' "${STEPS[@]}"
  awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%-34s %7.1f s\n", "total", b - a }'
  if [ "$rc" -eq 0 ]; then echo "deb-test: PASS"; else echo "deb-test: FAIL (exit $rc)" >&2; fi
  exit "$rc"
}
trap cleanup EXIT

# --- the clean copy --------------------------------------------------------------------------
step "copy the tree ($MODE)"
mkdir -p "$SRC"
if [ "$MODE" = head ]; then
  git -C "$ROOT" archive --format=tar HEAD | tar -x -C "$SRC"
  echo "deb-test: $(git -C "$ROOT" rev-parse --short HEAD) ($(git -C "$ROOT" log -1 --format=%s HEAD | cut -c1-60))"
else
  # Tracked and untracked, not ignored; files deleted in the working tree are left out.
  (cd "$ROOT" && git ls-files -z --cached --others --exclude-standard |
     while IFS= read -r -d '' f; do [ ! -e "$f" ] || printf '%s\0' "$f"; done |
     tar --null -T - -cf -) | tar -x -C "$SRC"
fi
[ -f "$SRC/debian/control" ] || { echo "deb-test: no debian/ in the $MODE tree" >&2; exit 1; }

if [ -z "${DEB_TEST_PROFILES+x}" ]; then
  if [ -f "$SRC/python/meson.build" ]; then DEB_TEST_PROFILES=""; else DEB_TEST_PROFILES=nopython; fi
fi
PROFILE_ARGS=()
[ -z "$DEB_TEST_PROFILES" ] || PROFILE_ARGS=("-P$DEB_TEST_PROFILES")
echo "deb-test: build profiles: ${DEB_TEST_PROFILES:-none}"

# --- dependencies ----------------------------------------------------------------------------
step "check/install build and test deps"
TEST_DEPS=(gstreamer1.0-tools gstreamer1.0-plugins-base gstreamer1.0-plugins-good
           gstreamer1.0-plugins-bad python3 g++ pkg-config binutils lintian)
missing_test=()
for p in "${TEST_DEPS[@]}"; do
  dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^i' || missing_test+=("$p")
done
if ! (cd "$SRC" && dpkg-checkbuilddeps "${PROFILE_ARGS[@]}") || [ ${#missing_test[@]} -gt 0 ]; then
  if [ "${DEB_TEST_INSTALL_DEPS:-1}" = 0 ]; then
    echo "deb-test: missing dependencies (test: ${missing_test[*]:-none}); DEB_TEST_INSTALL_DEPS=0" >&2
    exit 1
  fi
  "${APT[@]}" update
  [ ${#missing_test[@]} -eq 0 ] || "${APT[@]}" install --no-install-recommends "${missing_test[@]}"
  "${APT[@]}" build-dep --no-install-recommends "${PROFILE_ARGS[@]/#-P/--build-profiles=}" "$SRC"
fi

# --- build -----------------------------------------------------------------------------------
step "dpkg-buildpackage -b"
JOBS=$(nproc)
# No -dbgsym packages (and so no debug information compiled, debian/rules): the test does not
# use them, and they cost a third of the build. DEB_TEST_DDEBS=1 builds them.
[ "${DEB_TEST_DDEBS:-0}" = 1 ] || export DEB_BUILD_OPTIONS="${DEB_BUILD_OPTIONS:+$DEB_BUILD_OPTIONS }noddebs"
if ! (cd "$SRC" && dpkg-buildpackage -us -uc -b -j"$JOBS" "${PROFILE_ARGS[@]}") >"$WORK/build.log" 2>&1; then
  tail -n 60 "$WORK/build.log" >&2
  echo "deb-test: dpkg-buildpackage failed (whole log: DEB_TEST_OUT=DIR keeps build.log)" >&2
  exit 1
fi
grep -E "^dpkg-deb: building package" "$WORK/build.log" | sed 's/^/deb-test: /'
CHANGES=$(ls "$WORK"/*.changes)

# --- lintian ---------------------------------------------------------------------------------
step "lintian"
lintian_rc=0
lintian --fail-on error --display-level '>=warning' "$CHANGES" >"$WORK/lintian.log" 2>&1 || lintian_rc=$?
cat "$WORK/lintian.log"
echo "deb-test: lintian: $(grep -c '^E: ' "$WORK/lintian.log" || true) errors, $(grep -c '^W: ' "$WORK/lintian.log" || true) warnings"
[ "$lintian_rc" -eq 0 ] || { echo "deb-test: lintian reports errors (exit $lintian_rc)" >&2; exit 1; }

# --- install ---------------------------------------------------------------------------------
step "apt-get install ./*.deb"
installed_packages >"$BEFORE"
for p in "${PKGS[@]}"; do
  if dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^i'; then
    echo "deb-test: warning: $p was installed before; it is replaced now and purged at the end" >&2
  fi
done
INSTALLED=1
"${APT[@]}" install "$WORK"/*.deb >"$WORK/install.log" 2>&1 || { cat "$WORK/install.log" >&2; exit 1; }
dpkg-query -W -f='deb-test: installed ${Package} ${Version}\n' "${PKGS[@]}" 2>/dev/null || true

# --- the tests, from the system paths only ---------------------------------------------------
step "tests of the installed packages"
TEST="$WORK/test"
mkdir -p "$TEST"
cp -r "$SRC/examples/data/pin" "$TEST/pin"  # the bundled sample: data only
rm -rf "$SRC"                                # no build tree (nor source tree copy) from here on
cd "$TEST"
unset GST_PLUGIN_PATH GST_PLUGIN_PATH_1_0 GST_PLUGIN_SYSTEM_PATH GST_PLUGIN_SYSTEM_PATH_1_0 \
  LD_LIBRARY_PATH PYTHONPATH PKG_CONFIG_PATH BUILD_DIR
export GST_REGISTRY="$TEST/gst-registry.bin"
MA=$(dpkg-architecture -qDEB_HOST_MULTIARCH)
fail() { echo "deb-test: FAIL: $*" >&2; exit 1; }

echo "deb-test: no RUNPATH in the installed binaries"
for f in /usr/lib/"$MA"/libgst-dtt-1.0.so.0 /usr/lib/"$MA"/libgst-dtt-meta-1.0.so.0 \
         /usr/lib/"$MA"/gstreamer-1.0/libgstdtt.so /usr/bin/dtt-*; do
  dyn=$(readelf -d "$f") || fail "$f: readelf cannot read it"
  ! grep -E 'RPATH|RUNPATH' <<<"$dyn" || fail "$f has a RUNPATH/RPATH"
done

echo "deb-test: gst-inspect-1.0 dtt"
gst-inspect-1.0 dtt >"$TEST/inspect.txt" 2>&1 || { cat "$TEST/inspect.txt" >&2; fail "gst-inspect-1.0 dtt"; }
grep -E "Filename|Version" "$TEST/inspect.txt" | sed 's/^ */deb-test:   /'
plugin=$(awk '$1 == "Filename" {print $2; exit}' "$TEST/inspect.txt")
# /lib/... or /usr/lib/... (merged /usr): the file gstreamer1.0-dtt installed, not a build tree's.
if [ "$(readlink -f "$plugin")" != "$(readlink -f "/usr/lib/$MA/gstreamer-1.0/libgstdtt.so")" ] ||
   ! dpkg -S "/usr/lib/$MA/gstreamer-1.0/libgstdtt.so" | grep -q '^gstreamer1.0-dtt:'; then
  fail "the plugin was loaded from $plugin, not from gstreamer1.0-dtt's /usr/lib/$MA/gstreamer-1.0"
fi
for e in dttgradient dttmatch dttnms dttoverlay dttjson dttdetect dttlearn dttrank dttpublish; do
  grep -qE "^ *$e:" "$TEST/inspect.txt" || { cat "$TEST/inspect.txt" >&2; fail "element $e missing"; }
done
echo "deb-test:   9 elements: $(grep -oE '^ *dtt[a-z]+:' "$TEST/inspect.txt" | tr -d ' :' | tr '\n' ' ')"

echo "deb-test: the tools' --help and manual pages"
for t in dtt-train dtt-detect dtt-inspect dtt-eval dtt-rank dtt-render-cutouts; do
  [ "$(command -v "$t")" = /usr/bin/$t ] || fail "$t is not /usr/bin/$t"
  "$t" --help >"$TEST/$t.help" 2>&1 || { cat "$TEST/$t.help" >&2; fail "$t --help"; }
  grep -q "^Usage: $t" "$TEST/$t.help" || fail "$t --help prints no usage"
  [ -e /usr/share/man/man1/$t.1.gz ] || fail "no manual page for $t"
done
head -n 1 "$TEST/dtt-train.help" | sed 's/^/deb-test:   /'

HAVE_PY=0
if ls "$WORK"/python3-gstdtt_*.deb >/dev/null 2>&1; then
  HAVE_PY=1
  echo "deb-test: python3 -c 'import gstdtt'"
  py=$(cd / && python3 -c 'import gstdtt; print(gstdtt.__file__)') || fail "import gstdtt"
  echo "deb-test:   $py"
  case "$py" in /usr/lib/python3/dist-packages/*) ;; *) fail "gstdtt imported from $py" ;; esac
  dyn=$(readelf -d "$py") || fail "$py: readelf cannot read it"
  ! grep -E 'RPATH|RUNPATH' <<<"$dyn" || fail "$py has a RUNPATH/RPATH"
else
  echo "deb-test: no python3-gstdtt package built (profile nopython); Python module not tested"
fi

echo "deb-test: demo: dtt-train on the bundled pin"
dtt-train --image pin/train.png --auto-mask --name pin --rotations 0:355:5 --scales 0.8:1.2:0.1 \
  --output pin.dtt --overwrite 2>train.log || { cat train.log >&2; fail "dtt-train"; }
tail -n 1 train.log | sed 's/^/deb-test:   /'
dtt-inspect pin.dtt >inspect-model.txt || fail "dtt-inspect"
sed -n '1,3s/^/deb-test:   /p' inspect-model.txt

echo "deb-test: demo: record the bundled frames into a clip, replay it through the installed plugin"
gst-launch-1.0 -q multifilesrc location=pin/frames/%02d.jpg start-index=0 stop-index=7 \
  caps="image/jpeg,framerate=2/1" ! jpegparse ! avimux ! filesink location=clip.avi ||
  fail "recording the clip"
gst-launch-1.0 -q filesrc location=clip.avi ! decodebin ! videoconvert ! video/x-raw,format=BGR ! \
  dttgradient model=pin.dtt ! dttmatch model=pin.dtt threshold=75 threads=2 refine=full ! \
  dttnms overlap=mask ! dttoverlay model=pin.dtt draw=contour+rbox+label ! \
  dttjson location=detections.jsonl ! videoconvert ! jpegenc ! avimux ! filesink location=annotated.avi ||
  fail "the pipeline"
python3 - detections.jsonl <<'PY' || fail "the detections"
import json, sys
frames = [json.loads(line) for line in open(sys.argv[1])]
per_frame = [len(f["objects"]) for f in frames]
objects = {o["object"] for f in frames for o in f["objects"]}
print(f"deb-test:   {len(frames)} frames, {sum(per_frame)} detections ({', '.join(sorted(objects)) or 'none'}), "
      f"per frame: {' '.join(map(str, per_frame))}")
if len(frames) != 8:
    sys.exit(f"expected 8 frames, got {len(frames)}")
if sum(per_frame) == 0 or objects != {"pin"}:
    sys.exit("no pin detections")
PY
[ -s annotated.avi ] || fail "no annotated video"

echo "deb-test: dtt-detect on the bundled frames"
dtt-detect --model pin.dtt --threshold 75 pin/frames/*.jpg >detect.jsonl || fail "dtt-detect"
n=$(python3 -c 'import json,sys; print(sum(len(json.loads(l)["detections"]) for l in open(sys.argv[1])))' detect.jsonl)
echo "deb-test:   $n detections in 8 images"
[ "$n" -gt 0 ] || fail "dtt-detect found nothing"

if [ "$HAVE_PY" = 1 ]; then
  echo "deb-test: gstdtt: the model dtt-train made, on the bundled frames"
  python3 - pin.dtt pin/frames <<'PY' || fail "gstdtt on the bundled frames"
import glob, os, sys
import gstdtt
model = gstdtt.Model.load(sys.argv[1])
frames = sorted(glob.glob(os.path.join(sys.argv[2], "*.jpg")))
n = sum(len(model.detect(gstdtt.imread(f), threshold=75)) for f in frames)
print(f"deb-test:   gstdtt {gstdtt.__version__}: {n} detections in {len(frames)} images")
if n == 0:
    sys.exit("gstdtt found nothing")
PY
fi

echo "deb-test: a program built against libgst-dtt-1.0-dev (pkg-config gst-dtt-1.0 gst-dtt-meta-1.0)"
cat >consumer.cpp <<'CPP'
#include <dtt/model.hpp>
#include <dtt/gst/detection_meta.h>
#include <cstdio>
int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  dtt::Model model = dtt::loadModel(argv[1]);
  GstBuffer* buffer = gst_buffer_new();
  DttDetection d[1];
  guint n = dtt_buffer_get_detections(buffer, d, 1);
  gst_buffer_unref(buffer);
  std::printf("%zu objects, %zu templates, %u detections on an empty buffer\n",
              model.objects.size(), model.templates.size(), n);
  return model.templates.empty() || n != 0;
}
CPP
# shellcheck disable=SC2046
g++ -std=c++17 -o consumer consumer.cpp $(pkg-config --cflags --libs gst-dtt-1.0 gst-dtt-meta-1.0) ||
  fail "building against the -dev package"
./consumer pin.dtt >consumer.txt || { cat consumer.txt >&2; fail "the program built against the -dev package"; }
sed 's/^/deb-test:   /' consumer.txt
