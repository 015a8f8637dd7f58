# Detection metadata on GStreamer buffers: what dttmatch writes and what apps read.
dttmeta_inc = include_directories('include')
dttmeta_lib = static_library('dttmeta', 'detection_meta.cpp', 'detections.cpp', 'ranking_meta.cpp',
  include_directories : dttmeta_inc,
  dependencies : [dttcore_dep, gst_dep, gstvideo_dep, json_dep],
  pic : true)
dttmeta_dep = declare_dependency(link_with : dttmeta_lib, include_directories : dttmeta_inc,
  dependencies : [dttcore_dep, gst_dep, gstvideo_dep, json_dep])
