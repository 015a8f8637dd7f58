# Rendering and learning from meshes (needs Assimp and OSMesa).
if is_variable('dttrender_dep')
  render_tests = {
    'render-mesh-io' : 'test_mesh_io.cpp',
    'render-render' : 'test_render.cpp',
    'render-view-sampling' : 'test_view_sampling.cpp',
    'render-mesh-train' : 'test_mesh_train.cpp',
    'render-pose-refine' : 'test_pose_refine.cpp',
    'render-online-turntable' : 'test_online_turntable.cpp',
  }
  foreach name, src : render_tests
    exe = executable(name, src,
      cpp_args : test_data_args,
      dependencies : [dttrender_dep, json_dep, gtest_dep])
    test(name, exe, env : test_env, suite : 'render', timeout : 120)
  endforeach
  if tool_targets.has_key('dtt-train') and tool_targets.has_key('dtt-detect')
    exe = executable('render-tools', 'test_tools_mesh.cpp',
      cpp_args : test_data_args,
      dependencies : [dttrender_dep, json_dep, gtest_dep])
    test('render-tools', exe, env : test_env, suite : 'render', timeout : 120,
      depends : [tool_targets['dtt-train'], tool_targets['dtt-detect']])
  endif
endif
