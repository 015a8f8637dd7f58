opencv_rgbd_ok = cxx.has_header('opencv2/rgbd/linemod.hpp', dependencies : opencv_dep)
if opencv_rgbd_ok
  bench_linemod = executable('bench-linemod', 'bench_linemod.cpp',
    dependencies : [dttcore_dep, bench_common_dep, json_dep])
endif
