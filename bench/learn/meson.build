if opencv_rgbd_ok
  executable('dtt-bench-learn', 'learn_bench.cpp', dependencies : [dttcore_dep, bench_common_dep],
    cpp_args : ['-DDTT_DATA_DEFAULT="' + dtt_data_default + '"'])
endif
