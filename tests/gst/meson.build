# GStreamer element, pipeline and replay tests (GoogleTest + GstHarness).
if not (gstcheck_dep.found() and gstapp_dep.found() and is_variable('dtt_plugin'))
  subdir_done()
endif

gst_test_util = static_library('dtt-gst-test-util', 'gst_test_util.cpp',
  cpp_args : test_data_args,
  dependencies : [dttcore_dep, gst_dep, gstvideo_dep, opencv_dep, gtest_nomain_dep])
gst_test_deps = [dttmeta_dep, dttcore_dep, gst_dep, gstbase_dep, gstvideo_dep, gstcheck_dep, gstapp_dep,
                 opencv_dep, json_dep, gtest_nomain_dep]

gst_test_env = test_env
gst_test_env.set('GST_PLUGIN_PATH', dtt_plugin_dir)
gst_test_env.set('GST_REGISTRY_FORK', 'no')

# ThreadSanitizer builds: GLib's locks made visible to TSan (tests/sanitizers/tsan_glib_sync.cpp).
gst_tsan_src = []
if get_option('b_sanitize') == 'thread'
  gst_tsan_src = files('../sanitizers/tsan_glib_sync.cpp')
endif

foreach t : [['gst-elements', 'test_elements.cpp', 120],
             ['gst-pipelines', 'test_pipelines.cpp', 240],
             ['gst-vot-replay', 'test_vot_replay.cpp', 240],
             ['gst-learn', 'test_learn.cpp', 240],
             ['gst-rank', 'test_rank.cpp', 120]]
  exe = executable('test-' + t[0], t[1], 'test_main.cpp', gst_tsan_src,
    export_dynamic : gst_tsan_src.length() > 0,
    cpp_args : test_data_args + ['-DDTT_TEST_BINARY="' + t[0] + '"'],
    link_with : gst_test_util,
    dependencies : gst_test_deps)
  # gst-pipelines also runs dtt-train and dtt-detect (the tool-versus-bin test).
  test(t[0], exe, env : gst_test_env, timeout : t[2], suite : 'gst',
    depends : [dtt_plugin, tool_targets['dtt-train'], tool_targets['dtt-detect']])
endforeach

# dttpublish against a real mosquitto broker (and librdkafka's mock cluster).
if is_variable('dttpublish_testing_dep')
  exe = executable('test-gst-publish', 'test_publish.cpp', 'test_main.cpp', gst_tsan_src,
    export_dynamic : gst_tsan_src.length() > 0,
    cpp_args : test_data_args + ['-DDTT_TEST_BINARY="gst-publish"'],
    link_with : gst_test_util,
    dependencies : gst_test_deps + [dttpublish_testing_dep, dttpublish_dep])
  test('gst-publish', exe, env : gst_test_env, timeout : 180, suite : 'gst', depends : [dtt_plugin])
  if 'dtt-train' in tool_targets
    test('gst-multi-camera-example', find_program('multi_camera_example.sh'),
      args : [meson.project_source_root(), meson.project_build_root()],
      depends : [dtt_plugin, tool_targets['dtt-train']], timeout : 120, suite : ['gst', 'demo'])
  endif
endif

# The embedding example (examples/app) and the demo the README starts with.
dtt_example_app = executable('dtt-example-app', '../../examples/app/dtt_app.cpp',
  dependencies : [gst_dtt_meta_dep, gst_dep, gstapp_dep])
if 'dtt-train' in tool_targets
  test('gst-demo-and-app', find_program('demo_and_app.sh'),
    args : [meson.project_source_root(), meson.project_build_root(), dtt_example_app],
    depends : [dtt_plugin, dtt_example_app, tool_targets['dtt-train']],
    timeout : 180, suite : ['gst', 'demo'])
endif

# The online-learning example (examples/teach.sh) on VOT ball1.
test('gst-teach-example', find_program('teach_example.sh'),
  args : [meson.project_source_root(), meson.project_build_root(), dtt_data_default],
  env : test_env, depends : [dtt_plugin], timeout : 120, suite : ['gst', 'demo'])

# The gst-python example (examples/python/detect_probe.py) against dttjson on the demo clip. In
# the demo suite: Python cannot load the sanitizer builds' plugin.
if 'dtt-train' in tool_targets
  test('gst-python-example', find_program('python_example.sh'),
    args : [meson.project_source_root(), meson.project_build_root()],
    depends : [dtt_plugin, tool_targets['dtt-train']], suite : ['gst', 'demo', 'python'], timeout : 120)
endif
