dtt_inspect = executable('dtt-inspect', 'main.cpp', dependencies : [gst_dtt_dep, cli_dep, json_dep], install : true,
  install_rpath : dtt_tool_rpath)
tool_targets += {'dtt-inspect' : dtt_inspect}
