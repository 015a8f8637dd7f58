# Ranking benchmark (not part of meson test: minutes). Run bench/rank/run.sh.
executable('dtt-bench-rank', 'rank_bench.cpp', dependencies : [dttcore_dep, bench_common_dep, cli_dep],
  cpp_args : ['-DDTT_DATA_DEFAULT="' + dtt_data_default + '"'])
