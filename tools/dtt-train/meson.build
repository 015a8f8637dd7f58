dtt_train = executable('dtt-train', 'main.cpp', dependencies : [dttcore_dep, cli_dep], install : true)
tool_targets += {'dtt-train' : dtt_train}
