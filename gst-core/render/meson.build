# Learning from meshes: camera files, mesh loading (Assimp), off-screen rendering (OSMesa), view
# sampling and mesh training. The camera reader has no heavy dependencies, so tools that only
# need intrinsics (dtt-detect) get it even where Assimp or OSMesa are missing.
render_inc = include_directories('include')

dttcamera_lib = static_library('dttcamera', 'src/camera_io.cpp',
  include_directories : render_inc, dependencies : [dttcore_dep, json_dep], pic : true)
dttcamera_dep = declare_dependency(link_with : dttcamera_lib, include_directories : render_inc,
  dependencies : [dttcore_dep])
install_headers('include/dtt/camera_io.hpp', subdir : 'gst-dtt-1.0' / 'dtt')

assimp_dep = dependency('assimp', required : false)
osmesa_dep = dependency('osmesa', required : false)
if assimp_dep.found() and osmesa_dep.found()
  dttrender_lib = static_library('dttrender',
    'src/mesh.cpp', 'src/render.cpp', 'src/view_sampling.cpp', 'src/mesh_train.cpp', 'src/pose_refine.cpp',
    include_directories : render_inc,
    dependencies : [dttcore_dep, assimp_dep, osmesa_dep, opencv_dep],
    pic : true)
  dttrender_dep = declare_dependency(link_with : dttrender_lib, include_directories : render_inc,
    dependencies : [dttcore_dep, dttcamera_dep, assimp_dep, osmesa_dep])
  install_headers('include/dtt/mesh.hpp', 'include/dtt/mesh_train.hpp', 'include/dtt/pose_refine.hpp',
    'include/dtt/render.hpp', 'include/dtt/view_sampling.hpp', subdir : 'gst-dtt-1.0' / 'dtt')
else
  warning('assimp or osmesa not found: learning from meshes is not built')
endif
