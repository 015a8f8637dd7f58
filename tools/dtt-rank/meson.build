dtt_rank = executable('dtt-rank', 'main.cpp', dependencies : [dttcore_dep, cli_dep], install : true)
tool_targets += {'dtt-rank' : dtt_rank}
