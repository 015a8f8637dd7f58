cli_lib = static_library('dtt-cli', 'cli.cpp', dependencies : [dttcore_dep])
cli_dep = declare_dependency(link_with : cli_lib, include_directories : include_directories('.'),
  dependencies : [dttcore_dep])
