project('gst-dtt', 'cpp', 'c',
  version : '0.1.0',
  license : 'LGPL-2.1-or-later',
  meson_version : '>= 1.0.0',
  default_options : ['cpp_std=c++17', 'buildtype=release', 'optimization=3',
                     'warning_level=2', 'b_ndebug=if-release',
                     # .pc files relative to their folder: an install tree can move.
                     'pkgconfig.relocatable=true'])

cxx = meson.get_compiler('cpp')

opencv_dep = dependency('opencv4')
eigen_dep = dependency('eigen3')
zlib_dep = dependency('zlib')
json_dep = dependency('nlohmann_json')
tbb_dep = dependency('tbb')
thread_dep = dependency('threads')

# GStreamer parts are optional so the engine builds on machines without it.
gst_dep = dependency('gstreamer-1.0', version : '>= 1.22', required : get_option('gstreamer'))
gstbase_dep = dependency('gstreamer-base-1.0', version : '>= 1.22', required : get_option('gstreamer'))
gstvideo_dep = dependency('gstreamer-video-1.0', version : '>= 1.22', required : get_option('gstreamer'))
gstcheck_dep = dependency('gstreamer-check-1.0', version : '>= 1.22', required : false)
gstapp_dep = dependency('gstreamer-app-1.0', version : '>= 1.22', required : false)

gtest_dep = dependency('gtest', main : true, required : get_option('tests'))
gtest_nomain_dep = dependency('gtest', main : false, required : get_option('tests'))
benchmark_dep = dependency('benchmark', required : false)

# Where the real evaluation data lives (../shared/data beside the project).
dtt_data_default = meson.project_source_root() / '..' / 'shared' / 'data'

subdir('gst-core')
subdir('tools')
if gst_dep.found() and gstvideo_dep.found()
  subdir('plugins')
endif
# The Python module (pybind11); optional so that the engine builds without Python headers.
if import('fs').exists('python/meson.build')
  subdir('python')
endif
if gtest_dep.found()
  subdir('tests')
endif
subdir('bench')
