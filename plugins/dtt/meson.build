# The dtt GStreamer plugin (one .so with all elements).
dtt_plugin = shared_module('gstdtt',
  'plugin.cpp', 'pyramid_meta.cpp', 'raw_matches_meta.cpp', 'model_cache.cpp', 'video_mat.cpp',
  'gstdttgradient.cpp', 'gstdttmatch.cpp', 'gstdttnms.cpp', 'gstdttoverlay.cpp', 'gstdttjson.cpp',
  'gstdttdetect.cpp', 'gstdttlearn.cpp', 'learn_meta.cpp', 'gstdttrank.cpp',
  cpp_args : ['-DDTT_VERSION="' + meson.project_version() + '"', '-DGST_USE_UNSTABLE_API'],
  dependencies : [gst_dtt_meta_dep, gst_dtt_dep, gst_dep, gstbase_dep, gstvideo_dep, opencv_dep],
  install : true,
  install_rpath : dtt_plugin_rpath,
  install_dir : get_option('libdir') / 'gstreamer-1.0')
dtt_plugin_dir = meson.current_build_dir()
