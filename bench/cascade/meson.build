executable('dtt-bench-cascade', 'bench_cascade.cpp', dependencies : [dttcore_dep, bench_common_dep, json_dep])
