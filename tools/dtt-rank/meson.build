dtt_rank = executable('dtt-rank', 'main.cpp', dependencies : [gst_dtt_dep, cli_dep], install : true,
  install_rpath : dtt_tool_rpath)
tool_targets += {'dtt-rank' : dtt_rank}
