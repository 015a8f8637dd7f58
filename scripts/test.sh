#!/usr/bin/env bash
# README command 2: set up, then run the whole test suite (engine, tools, evaluation,
# rendering, GStreamer elements and pipelines, real-data tests on ../shared/data, the one-minute
# soak and the kill-during-save test, the install into a staged prefix, the Python module), the
# README's install snippet (a real install into /usr/local, undone), the Debian packages
# (scripts/deb-test.sh: build, lintian, install, test, purge), then the hardening checks
# (scripts/hardening.sh: ASan, UBSan and leak checks, fuzzing, ThreadSanitizer).
# DTT_HARDENING=0 skips the hardening checks, DTT_DEB_TEST=0 the Debian packages.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS
bash scripts/setup.sh
echo "test: setup and build took $((SECONDS - t0)) s"
t1=$SECONDS
meson test -C "${BUILD_DIR:-build}" --num-processes "$(nproc)" --print-errorlogs
echo "test: main suite took $((SECONDS - t1)) s"
# The README's install snippet, for real into /usr/local (root), uninstalled again.
t2=$SECONDS
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
$SUDO bash tests/docs/readme_install.sh "${BUILD_DIR:-build}"
echo "test: README install snippet took $((SECONDS - t2)) s"
# The Debian packages: built from a clean copy of HEAD, lintian, installed, tested from the
# system paths, purged (scripts/deb-test.sh). DTT_DEB_TEST=0 skips it.
if [ "${DTT_DEB_TEST:-1}" != 0 ]; then
  t3=$SECONDS
  bash scripts/deb-test.sh
  echo "test: Debian packages took $((SECONDS - t3)) s"
fi
if [ "${DTT_HARDENING:-1}" != 0 ]; then
  bash scripts/hardening.sh
fi
echo "test: everything passed in $((SECONDS - t0)) s"
