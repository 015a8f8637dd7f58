#!/usr/bin/env bash
# README command 1: set up, then learn the bundled pin, replay a recorded clip through
# dttgradient ! dttmatch ! dttnms ! dttoverlay ! dttjson, and write out/demo/annotated.avi and
# out/demo/detections.jsonl.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build} bash examples/demo.sh
