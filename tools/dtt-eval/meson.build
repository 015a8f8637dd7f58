# With the mesh reader (Assimp), dtt-eval also scores BOP's MSPD and ADD(-S).
eval_tool_deps = [gst_dtt_dep, cli_dep, json_dep]
eval_tool_args = []
if is_variable('dttrender_dep')
  eval_tool_args += '-DDTT_HAVE_MESHES'
endif
dtt_eval = executable('dtt-eval', 'main.cpp', dependencies : eval_tool_deps, cpp_args : eval_tool_args, install : true,
  install_rpath : dtt_tool_rpath)
tool_targets += {'dtt-eval' : dtt_eval}
