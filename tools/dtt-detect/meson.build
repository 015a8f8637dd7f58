dtt_detect = executable('dtt-detect', 'main.cpp', dependencies : [dttcore_dep, cli_dep, json_dep], install : true)
tool_targets += {'dtt-detect' : dtt_detect}
