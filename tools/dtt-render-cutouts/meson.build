# Needs the render library (Assimp and OSMesa).
if is_variable('dttrender_dep')
  dtt_render_cutouts = executable('dtt-render-cutouts', 'main.cpp', dependencies : [gst_dtt_dep, cli_dep],
    install : true, install_rpath : dtt_tool_rpath)
  tool_targets += {'dtt-render-cutouts' : dtt_render_cutouts}
endif
