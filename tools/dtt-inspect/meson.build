dtt_inspect = executable('dtt-inspect', 'main.cpp', dependencies : [dttcore_dep, cli_dep, json_dep], install : true)
tool_targets += {'dtt-inspect' : dtt_inspect}
