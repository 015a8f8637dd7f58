# Builds the two example programs against an installed gst-dtt, found by pkg-config alone:
#   meson setup build-app examples/app && ninja -C build-app
# (PKG_CONFIG_PATH=PREFIX/lib/x86_64-linux-gnu/pkgconfig when gst-dtt is not under /usr).
# Inside the gst-dtt tree, tests/gst/meson.build builds dtt_app.cpp too.
project('dtt-example-app', 'cpp', default_options : ['cpp_std=c++17', 'warning_level=2'])

# The engine: matching an image (no GStreamer).
executable('dtt-engine-example', 'dtt_engine.cpp',
  dependencies : [dependency('gst-dtt-1.0'), dependency('opencv4')])

# A pipeline in an app, reading the detections off the buffers with the metadata library.
executable('dtt-example-app', 'dtt_app.cpp',
  dependencies : [dependency('gst-dtt-meta-1.0'), dependency('gstreamer-app-1.0')])
