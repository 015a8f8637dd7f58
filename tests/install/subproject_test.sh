#!/usr/bin/env bash
# gst-dtt as a meson subproject: a project with subprojects/gst-dtt (a link to this tree)
# configures, gets gst-dtt-1.0 and gst-dtt-meta-1.0 from it, and compiles examples/app's two
# programs against them. Compiling only (the link would build the whole engine again).
#   usage: subproject_test.sh SOURCE_ROOT
set -euo pipefail
src=$(cd "$1" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$src/tests/install/subproject/meson.build" "$src/examples/app/dtt_engine.cpp" "$src/examples/app/dtt_app.cpp" "$tmp/"
mkdir "$tmp/subprojects"
ln -s "$src" "$tmp/subprojects/gst-dtt"
meson setup "$tmp/build" "$tmp" >"$tmp/setup.log" 2>&1 || { cat "$tmp/setup.log"; echo "subproject-test: FAIL: does not configure" >&2; exit 1; }
grep -q "Dependency gst-dtt-1.0 found: YES .*(overridden)" "$tmp/setup.log" && grep -q "Subproject gst-dtt finished" "$tmp/setup.log" ||
  { cat "$tmp/setup.log"; echo "subproject-test: FAIL: gst-dtt-1.0 did not come from the subproject" >&2; exit 1; }
objects=$(ninja -C "$tmp/build" -t targets all | sed -n 's/^\([^:]*\(dtt_engine\|dtt_app\)\.cpp\.o\): .*/\1/p')
[ "$(echo "$objects" | wc -l)" = 2 ] || { echo "subproject-test: FAIL: objects '$objects'" >&2; exit 1; }
# shellcheck disable=SC2086
ninja -C "$tmp/build" $objects >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; echo "subproject-test: FAIL: does not compile" >&2; exit 1; }
if grep -q -i warning "$tmp/build.log"; then cat "$tmp/build.log"; echo "subproject-test: FAIL: warnings" >&2; exit 1; fi
echo "subproject-test: gst-dtt-1.0 and gst-dtt-meta-1.0 from the subproject; both examples compile against them"
