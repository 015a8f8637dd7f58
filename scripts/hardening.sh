#!/usr/bin/env bash
# The hardening checks, run by scripts/test.sh after the main suite (DTT_HARDENING=0 skips them):
#   1. an ASan + UBSan build with clang (build-san), also the libFuzzer targets' build;
#   2. the core, model, evaluation and element tests in it, with LeakSanitizer on (our leaks fail,
#      tests/sanitizers/lsan.supp names GLib's and GStreamer's one-time allocations), and a probe
#      that leaks on purpose must be caught;
#   3. every fuzz target for DTT_FUZZ_SECONDS (default 15) on the committed seeds, two at a time;
#   4. a ThreadSanitizer build (build-tsan) of the element tests, running the tests that change
#      settings and swap models from other threads with a threaded matcher.
# Each stage prints how long it took. Needs clang and libclang-rt-14-dev (scripts/setup.sh).
#   usage: scripts/hardening.sh [asan] [fuzz] [tsan]     (no argument: every stage)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
SAN=${SAN_BUILD_DIR:-build-san}
TSAN=${TSAN_BUILD_DIR:-build-tsan}
FUZZ_SECONDS=${DTT_FUZZ_SECONDS:-15}
jobs=$(nproc)

timings=()
stage() {
  local name=$1
  shift
  local t0=$SECONDS
  echo "hardening: --- $name"
  "$@"
  local dt=$((SECONDS - t0))
  timings+=("$(printf '%-28s %4d s' "$name" "$dt")")
  echo "hardening: $name took ${dt} s"
}

# Sanitizer builds: -O1 with line tables (readable stacks at a fraction of -O3's build time);
# asserts on. -Db_lundef=false: the plugin and libraries leave the sanitizer runtime to the
# executable.
san_opts=(-Dbuildtype=plain -Doptimization=1 -Dcpp_args="-gline-tables-only -fno-omit-frame-pointer"
          -Dc_args="-gline-tables-only -fno-omit-frame-pointer"
          -Db_lundef=false -Dgstreamer=enabled -Dtests=enabled)
configure() {
  local dir=$1
  shift
  if [ -f "$dir/build.ninja" ]; then
    meson setup --reconfigure "$dir" >/dev/null
  else
    CC=clang CXX=clang++ meson setup "$dir" "${san_opts[@]}" "$@" >/dev/null
  fi
}

san_suites=(core eval gst fuzz sanitizers)
# Only what the sanitizer suites run (their executables and the tools they depend on), not the
# benchmarks nor the rendering tests: a third of the build time.
targets_of_suites() {
  meson introspect "$1" --tests | python3 -c '
import json, os, sys
build, suites = os.path.abspath(sys.argv[1]), set(sys.argv[2:])
targets = set()
for t in json.load(sys.stdin):
    mine = set(s.split(":")[-1] for s in t["suite"])
    if suites & mine and "demo" not in mine:
        exe = t["cmd"][0]
        if exe.startswith(build + "/"):
            targets.add(os.path.relpath(exe, build))
        targets.update(t["depends"])
print("\n".join(sorted(targets)))' "$1" "${@:2}"
}
build_san() {
  configure "$SAN" -Db_sanitize=address,undefined -Dfuzzing=enabled
  mapfile -t wanted < <(targets_of_suites "$SAN" "${san_suites[@]}")
  # Depends are target ids; ninja wants file names: map them through introspection.
  mapfile -t files < <(meson introspect "$SAN" --targets | python3 -c '
import json, os, sys
wanted = set(sys.argv[2:])
for t in json.load(sys.stdin):
    for f in t["filename"]:
        rel = os.path.relpath(f, os.path.abspath(sys.argv[1]))
        if t["id"] in wanted or rel in wanted:
            print(rel)' "$SAN" "${wanted[@]}")
  ninja -C "$SAN" -j "$jobs" "${files[@]}"
}

# ASan aborts on the first error; UBSan reports stop the test too; leaks fail at exit.
asan_opts="halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1"
# GSlice off in the leak check, or leaked buffers stay reachable from its magazines and no leak
# shows (not in the TSan run: its gc-friendly clearing writes freed blocks from inside libglib,
# whose hand-over through GAsyncQueue TSan cannot see).
gslice=(G_SLICE=always-malloc G_DEBUG=gc-friendly)
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# Stacks with file and line: every sanitizer looks for llvm-symbolizer on PATH, which Debian's
# llvm-14 keeps in its own folder.
[ -x /usr/lib/llvm-14/bin/llvm-symbolizer ] && export PATH="$PATH:/usr/lib/llvm-14/bin"
export LSAN_OPTIONS="suppressions=$root/tests/sanitizers/lsan.supp:print_suppressions=0"
san_tests() {
  # The engine's own code keeps frame pointers: the fast unwinder gives whole stacks.
  env "${gslice[@]}" ASAN_OPTIONS=$asan_opts meson test -C "$SAN" --no-rebuild --num-processes "$jobs" --print-errorlogs \
    --suite core --suite eval --suite fuzz
  # GLib and GStreamer have none: without the slow unwinder a leak through g_malloc shows no
  # caller and no suppression can tell GLib's own from ours. The demo runs gst-launch-1.0, which
  # is not built with ASan and cannot load the ASan plugin.
  env "${gslice[@]}" ASAN_OPTIONS=$asan_opts:fast_unwind_on_malloc=0:malloc_context_size=40 \
    meson test -C "$SAN" --no-rebuild --num-processes "$jobs" --print-errorlogs \
    --suite gst --suite sanitizers --no-suite demo
}

fuzz() {
  # Two halves side by side, one per core; each run.sh reports its targets.
  local names=() a=() b=() i=0
  mapfile -t names < <(sed -n 's/^ *"\(fuzz-[a-z0-9-]*\) .*/\1/p' tests/fuzz/run.sh)
  for n in "${names[@]}"; do
    if [ $((i++ % 2)) -eq 0 ]; then a+=(--only "$n"); else b+=(--only "$n"); fi
  done
  local rc=0
  bash tests/fuzz/run.sh --seconds "$FUZZ_SECONDS" "${a[@]}" "$SAN" > "$SAN/fuzz-a.log" 2>&1 &
  local pa=$!
  bash tests/fuzz/run.sh --seconds "$FUZZ_SECONDS" "${b[@]}" "$SAN" > "$SAN/fuzz-b.log" 2>&1 || rc=1
  wait "$pa" || rc=1
  cat "$SAN/fuzz-a.log" "$SAN/fuzz-b.log"
  return $rc
}

build_tsan() {
  configure "$TSAN" -Db_sanitize=thread -Dfuzzing=disabled
  ninja -C "$TSAN" -j "$jobs" tests/gst/test-gst-pipelines tests/gst/test-gst-learn plugins/dtt/libgstdtt.so \
    tests/sanitizers/tsan-probe tests/publish/test-publish
}

# The pipeline tests with threads: settings changed and models swapped from other threads while a
# threaded matcher runs, the hot swap, a tee with two matchers. Then the probe: a real race through
# GStreamer's threads must be reported (GLib's locks are made visible by tsan_glib_sync.cpp).
# Online learning: dttlearn's saver thread and learning switched off from the app's thread, and
# dttmatch's watch-model thread swapping models under the streaming thread.
tsan_tests() {
  local opts="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tests/sanitizers/tsan.supp"
  TSAN_OPTIONS=$opts "$TSAN/tests/gst/test-gst-pipelines" \
    --gtest_filter='Pipeline.HotSwapWhilePlayingDropsNoFrames:Pipeline.SettingsAndSwapsFromOtherThreads:Pipeline.TeeWithTwoMatchersSharesOnePyramid'
  TSAN_OPTIONS=$opts "$TSAN/tests/gst/test-gst-learn" \
    --gtest_filter='Learn.LearningOffPassesFramesAndOverlayDrawsTheCount:WatchModel.*'
  # The publisher's queue, its thread and the backend's callbacks, against a real broker (the
  # element's own test is left out: GLib's thread pool and bus hand-offs are invisible to TSan).
  TSAN_OPTIONS=$opts "$TSAN/tests/publish/test-publish"
  meson test -C "$TSAN" --no-rebuild --print-errorlogs --suite sanitizers
}

# Arguments pick stages (asan, fuzz, tsan), e.g. `scripts/hardening.sh tsan`; none: all of them.
want() { [ $# -eq 0 ] && return 0; local s; for s in "${selected[@]}"; do [ "$s" = "$1" ] && return 0; done; return 1; }
selected=("$@")
for s in "${selected[@]}"; do
  case "$s" in asan|fuzz|tsan) ;; *) echo "hardening: unknown stage '$s' (asan, fuzz, tsan)" >&2; exit 2 ;; esac
done
if [ ${#selected[@]} -eq 0 ] || want asan || want fuzz; then stage "asan+ubsan build" build_san; fi
if [ ${#selected[@]} -eq 0 ] || want asan; then stage "asan+ubsan+leak tests" san_tests; fi
if [ ${#selected[@]} -eq 0 ] || want fuzz; then stage "fuzz (${FUZZ_SECONDS} s a target)" fuzz; fi
if [ ${#selected[@]} -eq 0 ] || want tsan; then
  stage "tsan build" build_tsan
  stage "tsan tests" tsan_tests
fi
echo "hardening: all stages passed"
printf 'hardening:   %s\n' "${timings[@]}"
