# A project that uses gst-dtt as a meson subproject (subprojects/gst-dtt): the engine and the
# metadata library come as dependencies, found by name through gst-dtt's override_dependency.
project('uses-gst-dtt', 'cpp', default_options : ['cpp_std=c++17', 'warning_level=2'])
gst_dtt = dependency('gst-dtt-1.0', fallback : ['gst-dtt'],
  default_options : ['tests=disabled', 'python=disabled', 'fuzzing=disabled'])
gst_dtt_meta = dependency('gst-dtt-meta-1.0', fallback : ['gst-dtt'])
executable('engine-example', 'dtt_engine.cpp', dependencies : gst_dtt)
executable('app-example', 'dtt_app.cpp', dependencies : [gst_dtt_meta, dependency('gstreamer-app-1.0')])
