train_deps = [gst_dtt_dep, cli_dep]
train_args = []
# Learning from meshes when the render library was built (Assimp and OSMesa found).
if is_variable('dttrender_dep')
  train_args += '-DDTT_HAVE_RENDER=1'
endif
dtt_train = executable('dtt-train', 'main.cpp', dependencies : train_deps, cpp_args : train_args, install : true,
  install_rpath : dtt_tool_rpath)
tool_targets += {'dtt-train' : dtt_train}
