#!/bin/sh
# LM-O benchmark, one command: bench/lmo/run.sh [--data DIR] [--out DIR] [lmo-bench options]
# Builds lmo-bench and dtt-eval in $DTT_BUILD (default: build/ of the project), then runs them.
# --data defaults to $DTT_DATA, else ../shared/data beside the project.
set -e
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${DTT_BUILD:-$root/build}
if [ ! -f "$build/build.ninja" ]; then
  echo "bench/lmo: no meson build in $build (run: meson setup $build, or set DTT_BUILD)" >&2
  exit 1
fi
ninja -C "$build" bench/lmo/lmo-bench tools/dtt-eval/dtt-eval >/dev/null
export DTT_DATA="${DTT_DATA:-$root/../shared/data}"
start=$(date +%s)
"$build/bench/lmo/lmo-bench" --eval "$build/tools/dtt-eval/dtt-eval" "$@"
echo "bench/lmo: took $(( $(date +%s) - start )) s" >&2
