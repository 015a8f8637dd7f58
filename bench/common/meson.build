bench_common_lib = static_library('dtt-bench-common', 'lmo_data.cpp', 'lmo_templates.cpp',
  dependencies : [dttcore_dep, opencv_dep, json_dep],
  cpp_args : ['-DDTT_DATA_DEFAULT="' + dtt_data_default + '"'])
bench_common_dep = declare_dependency(link_with : bench_common_lib,
  include_directories : include_directories('.'), dependencies : [dttcore_dep, opencv_dep, json_dep])
