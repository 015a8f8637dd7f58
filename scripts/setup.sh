#!/usr/bin/env bash
# Installs the Debian 12 packages gst-dtt needs (idempotent) and builds it into ./build.
#   BUILD_DIR   build folder (default: build)
#   DTT_SKIP_APT=1 skips the package step (for machines that already have everything)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}

PACKAGES=(
  meson ninja-build pkg-config g++ python3
  libopencv-dev libopencv-contrib-dev opencv-doc libeigen3-dev nlohmann-json3-dev libtbb-dev zlib1g-dev
  libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev gstreamer1.0-tools
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-plugins-bad gstreamer1.0-libav
  liblinear-dev libassimp-dev libosmesa6-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev llvm-14
  python3-torch python3-onnx python3-opencv python3-numpy
  pybind11-dev python3-dev python3-gst-1.0 python3-gi gir1.2-gstreamer-1.0 gir1.2-gst-plugins-base-1.0
  debhelper dh-python help2man lintian fakeroot
  libmosquitto-dev mosquitto mosquitto-clients librdkafka-dev
)

if [ "${DTT_SKIP_APT:-0}" != 1 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "setup: installing ${#PACKAGES[@]} Debian packages"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${PACKAGES[@]}"
fi

if [ -f "$BUILD_DIR/build.ninja" ]; then
  meson setup --reconfigure "$BUILD_DIR" >/dev/null
else
  meson setup "$BUILD_DIR" -Dgstreamer=enabled -Dtests=enabled -Dpython=enabled
fi
echo "setup: building in $BUILD_DIR"
ninja -C "$BUILD_DIR"
