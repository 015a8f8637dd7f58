# Detection metadata on GStreamer buffers: what dttmatch writes and what apps read.
dttmeta_inc = include_directories('include')
# Compiled against the engine's headers only: linking it is left to each user of the library, so
# the shared library below takes the engine from libgst-dtt-1.0 instead of a copy.
dttmeta_lib = static_library('dttmeta', 'detection_meta.cpp', 'detections.cpp', 'ranking_meta.cpp',
  include_directories : dttmeta_inc,
  dependencies : [dttcore_dep.partial_dependency(compile_args : true, includes : true), opencv_dep, gst_dep,
                  gstvideo_dep, json_dep],
  pic : true)
dttmeta_dep = declare_dependency(link_with : dttmeta_lib, include_directories : dttmeta_inc,
  dependencies : [dttcore_dep, gst_dep, gstvideo_dep, json_dep])

# The installed metadata library, for apps that read detections off buffers.
gst_dtt_meta_map = files('gst-dtt-meta.map')
gst_dtt_meta_lib = shared_library('gst-dtt-meta-' + dtt_api_version,
  link_whole : dttmeta_lib,
  dependencies : [gst_dtt_dep, gst_dep, gstvideo_dep],
  link_args : ['-Wl,--version-script=' + meson.current_source_dir() / 'gst-dtt-meta.map', '-Wl,-Bsymbolic-functions'],
  link_depends : gst_dtt_meta_map,
  version : meson.project_version(),
  soversion : dtt_soversion,
  install : true)
gst_dtt_meta_dep = declare_dependency(link_with : gst_dtt_meta_lib, include_directories : dttmeta_inc,
  dependencies : [gst_dtt_dep, gst_dep, gstvideo_dep], version : meson.project_version())
meson.override_dependency('gst-dtt-meta-' + dtt_api_version, gst_dtt_meta_dep)

install_headers('include/dtt/gst/detection_meta.h', 'include/dtt/gst/detections.hpp',
  'include/dtt/gst/ranking_meta.h', subdir : 'gst-dtt-' + dtt_api_version / 'dtt' / 'gst')
pkg.generate(gst_dtt_meta_lib,
  name : 'gst-dtt-meta-' + dtt_api_version,
  filebase : 'gst-dtt-meta-' + dtt_api_version,
  description : 'gst-dtt metadata: read and write dtt detections and rankings on GStreamer buffers',
  subdirs : 'gst-dtt-' + dtt_api_version,
  requires : ['gst-dtt-' + dtt_api_version, 'gstreamer-1.0', 'gstreamer-video-1.0'])

if import('fs').exists('dtt/meson.build')
  subdir('dtt')
endif
