#!/usr/bin/env bash
# Runs the README's "Install it" snippet as it stands (a real meson install into /usr/local, as
# root), checks what it printed, and uninstalls again (ninja uninstall, ldconfig), so the machine
# is left as it was. scripts/test.sh runs it after the main suite.
#   usage: readme_install.sh [BUILD_DIR]   (run from the project root; default build)
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
[ "$(id -u)" -eq 0 ] || { echo "readme-install: must run as root (the snippet installs into /usr/local)" >&2; exit 1; }
prefix=$(meson introspect "$build" --buildoptions | python3 -c '
import json, sys
print(next(o["value"] for o in json.load(sys.stdin) if o["name"] == "prefix"))')
[ "$prefix" = /usr/local ] || { echo "readme-install: $build's prefix is $prefix; the snippet is for /usr/local" >&2; exit 1; }
tmp=$(mktemp -d)
cleanup() {
  ninja -C "$build" uninstall >"$tmp/uninstall.log" 2>&1 || cat "$tmp/uninstall.log" >&2
  ldconfig
  rm -rf "$tmp"
}
trap cleanup EXIT
python3 tests/docs/snippet.py README.md install >"$tmp/install.sh"
# Debian's Python (the module is installed for it), whatever python3 comes first on PATH.
PATH="/usr/bin:$PATH" GST_REGISTRY="$tmp/registry.bin" bash -euo pipefail "$tmp/install.sh" >"$tmp/out.txt" 2>&1 ||
  { cat "$tmp/out.txt"; echo "readme-install: the README's install snippet failed" >&2; exit 1; }
grep -v "^Installing\|^Install\|^ninja\|^\s*$" "$tmp/out.txt" | tail -n 6
version=$(sed -n "s/^ *version *: *'\([0-9.]*\)'.*/\1/p" meson.build | head -n 1)
[ "$(grep -c "^$version$" "$tmp/out.txt")" = 2 ] || { echo "readme-install: pkg-config did not print $version twice" >&2; exit 1; }
loaded=$(sed -n 's/^ *Filename *//p' "$tmp/out.txt" | head -n 1)
libdir=$(meson introspect "$build" --buildoptions | python3 -c '
import json, sys
print(next(o["value"] for o in json.load(sys.stdin) if o["name"] == "libdir"))')
[ -n "$loaded" ] && [ "$(realpath "$loaded")" = "$(realpath "/usr/local/$libdir/gstreamer-1.0/libgstdtt.so")" ] ||
  { echo "readme-install: gst-inspect-1.0 loaded '$loaded', not the plugin installed in /usr/local/$libdir" >&2; exit 1; }
grep -q "^gstdtt $version$" "$tmp/out.txt" || { echo "readme-install: the Python module did not import" >&2; exit 1; }
echo "readme-install: the install snippet works as written; uninstalled again"
