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
  'src/search_area.cpp',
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
  'src/area_resize.cpp',
  'src/verify.cpp',
  'src/proposals.cpp',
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
foreach m : ['eval', 'render', 'publish']
  if import('fs').exists(m / 'meson.build')
    subdir(m)
  endif
endforeach

# The installed engine: one versioned shared library of the static parts above. A version script
# exports the dtt namespace only (OpenCV's and the standard library's inline code and liblinear
# stay inside), and -Bsymbolic-functions keeps the engine's calls to itself
# direct. Tests, benchmarks and fuzz targets link the static parts; the plugin, the tools and
# the Python module link this.
dtt_api_version = '1.0'
dtt_soversion = '0'
gst_dtt_map = files('gst-dtt.map')
gst_dtt_whole = [dttcore_lib, dtteval_lib, dttcamera_lib]
gst_dtt_inc = [core_inc, eval_inc, render_inc]
gst_dtt_private_deps = core_deps
if is_variable('dttrender_lib')
  gst_dtt_whole += dttrender_lib
  gst_dtt_private_deps += [assimp_dep, osmesa_dep]
endif
# Outside /usr (e.g. /usr/local or a user prefix) installed programs find the libraries by rpath:
# relative to themselves for the tools and the plugin, so that an install tree can move (and
# the staged DESTDIR tree the install test uses works as it stands); the prefix's libdir for the
# Python module, whose folder depends on the Python installation.
dtt_libdir = get_option('libdir')
dtt_system_prefix = get_option('prefix') == '/usr'
dtt_install_rpath = dtt_system_prefix ? '' : get_option('prefix') / dtt_libdir
dtt_tool_rpath = dtt_install_rpath
if not dtt_system_prefix and get_option('bindir') == 'bin' and not dtt_libdir.startswith('/')
  dtt_tool_rpath = '$ORIGIN/../' + dtt_libdir
endif
dtt_plugin_rpath = dtt_system_prefix ? '' : '$ORIGIN/..'
gst_dtt_lib = shared_library('gst-dtt-' + dtt_api_version,
  link_whole : gst_dtt_whole,
  dependencies : gst_dtt_private_deps,
  link_args : ['-Wl,--version-script=' + meson.current_source_dir() / 'gst-dtt.map', '-Wl,-Bsymbolic-functions'],
  link_depends : gst_dtt_map,
  version : meson.project_version(),
  soversion : dtt_soversion,
  install : true)
# What a program (or a meson project with gst-dtt as a subproject) needs: the public headers
# include OpenCV's and nlohmann-json's.
gst_dtt_dep = declare_dependency(link_with : gst_dtt_lib, include_directories : gst_dtt_inc,
  dependencies : [opencv_dep, json_dep], version : meson.project_version())
meson.override_dependency('gst-dtt-' + dtt_api_version, gst_dtt_dep)

dtt_header_dir = 'gst-dtt-' + dtt_api_version / 'dtt'
# dtt/simd.hpp is the kernels' internal interface, not installed.
install_headers(files('include/dtt/atomic_file.hpp', 'include/dtt/cascade.hpp', 'include/dtt/color.hpp',
    'include/dtt/defaults.hpp', 'include/dtt/detection_json.hpp', 'include/dtt/draw.hpp',
    'include/dtt/gradient.hpp', 'include/dtt/matcher.hpp', 'include/dtt/model.hpp', 'include/dtt/nms.hpp',
    'include/dtt/online.hpp', 'include/dtt/params.hpp', 'include/dtt/proposals.hpp',
    'include/dtt/pyramid.hpp', 'include/dtt/rank.hpp', 'include/dtt/refine.hpp', 'include/dtt/regions.hpp', 'include/dtt/shape.hpp', 'include/dtt/train.hpp', 'include/dtt/verify.hpp',
    'include/dtt/types.hpp'),
  subdir : dtt_header_dir)
install_subdir('include/dtt/learn', install_dir : get_option('includedir') / dtt_header_dir)

pkg = import('pkgconfig')
pkg.generate(gst_dtt_lib,
  name : 'gst-dtt-' + dtt_api_version,
  filebase : 'gst-dtt-' + dtt_api_version,
  description : 'gst-dtt engine: gradient-orientation template matching (LINE-2D, DTT), training, evaluation',
  subdirs : 'gst-dtt-' + dtt_api_version,
  requires : ['opencv4', 'nlohmann_json'],
  # Where the plugin went, as gstreamer-1.0.pc names its own (GST_PLUGIN_PATH outside /usr).
  variables : ['pluginsdir=${libdir}/gstreamer-1.0'])

if gst_dep.found() and gstvideo_dep.found() and import('fs').exists('meta/meson.build')
  subdir('meta')
endif
