dtt_eval = executable('dtt-eval', 'main.cpp', dependencies : [dtteval_dep, cli_dep, json_dep], install : true)
tool_targets += {'dtt-eval' : dtt_eval}
