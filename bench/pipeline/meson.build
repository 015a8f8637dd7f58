# Pipeline throughput benchmark (not a test: run it by hand, see pipeline_bench.cpp).
if is_variable('dtt_plugin') and gstapp_dep.found()
  executable('dtt-bench-pipeline', 'pipeline_bench.cpp',
    cpp_args : ['-DDTT_PLUGIN_DIR="' + dtt_plugin_dir + '"',
                '-DDTT_DATA_DEFAULT="' + dtt_data_default + '"',
                '-DDTT_BENCH_SCRATCH="' + meson.current_build_dir() / 'scratch' + '"'],
    dependencies : [dttcore_dep, gst_dep, gstapp_dep, opencv_dep])
endif
