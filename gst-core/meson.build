# The engine: plain C++ on OpenCV, no GStreamer.
core_inc = include_directories('include')

# One static library per instruction set, so each kernel file gets only its own flags.
simd_sse = static_library('dtt-simd-sse', 'src/simd/kernels_sse.cpp',
  cpp_args : ['-mssse3', '-msse4.1'], include_directories : core_inc)
simd_avx2 = static_library('dtt-simd-avx2', 'src/simd/kernels_avx2.cpp',
  cpp_args : ['-mavx2'], include_directories : core_inc)

core_sources = files(
  'src/gradient.cpp',
  'src/matcher.cpp',
  'src/model.cpp',
  'src/model_io.cpp',
  'src/nms.cpp',
  'src/refine.cpp',
  'src/draw.cpp',
  'src/shape.cpp',
  'src/atomic_file.cpp',
  'src/cascade.cpp',
  'src/color.cpp',
  'src/detection_json.cpp',
  'src/pyramid.cpp',
  'src/simd.cpp',
  'src/simd/kernels_scalar.cpp',
  'src/train.cpp',
  'src/online.cpp',
  'src/regions.cpp',
  'src/rank.cpp',
  'src/learn/negatives.cpp',
  'src/learn/feature_svm.cpp',
  'src/learn/dtt_train.cpp',
  'src/learn/view_positives.cpp',
  'src/learn/cluster.cpp',
  'src/learn/boost.cpp',
  'src/learn/mip.cpp',
  'src/learn/dtt_opt.cpp',
  'src/learn/calibration.cpp',
  'src/learn/feature_tuning.cpp',
)

# liblinear ships no pkg-config file on Debian 12.
liblinear_dep = cxx.find_library('linear', has_headers : ['linear.h'])
core_deps = [opencv_dep, eigen_dep, zlib_dep, tbb_dep, thread_dep, json_dep, liblinear_dep]
dttcore_lib = static_library('dttcore', core_sources,
  include_directories : core_inc,
  dependencies : core_deps,
  link_whole : [simd_sse, simd_avx2],
  pic : true)
dttcore_dep = declare_dependency(link_with : dttcore_lib, include_directories : core_inc,
  dependencies : core_deps)

# Further engine modules live in their own folders with their own meson.build.
foreach m : ['eval', 'render']
  if import('fs').exists(m / 'meson.build')
    subdir(m)
  endif
endforeach
if gst_dep.found() and gstvideo_dep.found() and import('fs').exists('meta/meson.build')
  subdir('meta')
endif
