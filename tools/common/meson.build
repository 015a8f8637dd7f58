# Needs the engine's headers only; each program links the engine it uses (the tools the shared
# library, the benchmarks the static one).
cli_lib = static_library('dtt-cli', 'cli.cpp',
  dependencies : [dttcore_dep.partial_dependency(compile_args : true, includes : true), opencv_dep])
cli_dep = declare_dependency(link_with : cli_lib, include_directories : include_directories('.'))
