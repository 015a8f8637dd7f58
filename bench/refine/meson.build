if opencv_rgbd_ok
  executable('dtt-bench-refine', 'refine_bench.cpp', dependencies : [dttcore_dep, dtteval_dep, bench_common_dep, json_dep])
endif
