# dtt-eval's library: GT and detection readers, matching, metrics and reports (plain C++).
eval_inc = include_directories('include')
dtteval_lib = static_library('dtteval',
  files('src/json_util.cpp', 'src/ground_truth.cpp', 'src/detections_io.cpp', 'src/metrics.cpp',
        'src/evaluate.cpp', 'src/report.cpp', 'src/plot.cpp', 'src/composites.cpp'),
  include_directories : eval_inc,
  dependencies : [dttcore_dep, opencv_dep, json_dep],
  pic : true)
dtteval_dep = declare_dependency(link_with : dtteval_lib, include_directories : eval_inc,
  dependencies : [dttcore_dep, opencv_dep, json_dep])
install_headers('include/dtt/eval.hpp', 'include/dtt/composites.hpp', subdir : 'gst-dtt-1.0' / 'dtt')
