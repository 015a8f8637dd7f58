#!/usr/bin/env bash
# README command 2: set up, then run the whole test suite (engine, tools, evaluation,
# rendering, GStreamer elements and pipelines, real-data tests on ../shared/data).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
meson test -C "${BUILD_DIR:-build}" --num-processes "$(nproc)" --print-errorlogs
