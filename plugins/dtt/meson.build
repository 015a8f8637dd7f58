# The dtt GStreamer plugin (one .so with all elements). dttpublish comes with libmosquitto.
dtt_plugin_src = ['plugin.cpp', 'pyramid_meta.cpp', 'raw_matches_meta.cpp', 'model_cache.cpp', 'video_mat.cpp',
  'frame_record.cpp', 'gstdttgradient.cpp', 'gstdttmatch.cpp', 'gstdttnms.cpp', 'gstdttoverlay.cpp', 'gstdttjson.cpp',
  'gstdttdetect.cpp', 'gstdttlearn.cpp', 'learn_meta.cpp', 'gstdttrank.cpp', 'gstdttverify.cpp']
dtt_plugin_deps = [gst_dtt_meta_dep, gst_dtt_dep, gst_dep, gstbase_dep, gstvideo_dep, opencv_dep]
dtt_plugin_args = ['-DDTT_VERSION="' + meson.project_version() + '"', '-DGST_USE_UNSTABLE_API']
if is_variable('dttpublish_dep')
  dtt_plugin_src += 'gstdttpublish.cpp'
  dtt_plugin_deps += dttpublish_dep
  dtt_plugin_args += '-DDTT_HAVE_PUBLISH'
endif
dtt_plugin = shared_module('gstdtt', dtt_plugin_src,
  cpp_args : dtt_plugin_args,
  dependencies : dtt_plugin_deps,
  install : true,
  install_rpath : dtt_plugin_rpath,
  install_dir : get_option('libdir') / 'gstreamer-1.0')
dtt_plugin_dir = meson.current_build_dir()
