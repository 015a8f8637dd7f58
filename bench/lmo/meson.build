# LM-O benchmark (not part of meson test: it takes minutes). Run bench/lmo/run.sh.
if is_variable('dttrender_dep') and tool_targets.has_key('dtt-eval') and cxx.has_header('opencv2/rgbd/linemod.hpp', dependencies : opencv_dep)
  lmo_bench = executable('lmo-bench', 'lmo_bench.cpp', 'linemod_engine.cpp',
    cpp_args : ['-DDTT_EVAL_BIN="' + tool_targets['dtt-eval'].full_path() + '"'],
    dependencies : [dttrender_dep, cli_dep, json_dep, opencv_dep])
  executable('lmo-pose-select', 'pose_select.cpp', dependencies : [dttrender_dep, dtteval_dep, bench_common_dep, cli_dep, json_dep])
endif
