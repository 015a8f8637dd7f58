# Soak test of a live pipeline (bench/soak/README.md). The one-minute run is a test of suite
# 'soak'; longer runs by hand: dtt-soak --minutes 30.
if is_variable('dtt_plugin') and gstapp_dep.found() and gstvideo_dep.found()
  dtt_soak = executable('dtt-soak', 'soak.cpp', 'resources.cpp',
    cpp_args : ['-DDTT_PLUGIN_DIR="' + dtt_plugin_dir + '"',
                '-DDTT_DATA_DEFAULT="' + dtt_data_default + '"',
                '-DDTT_SOAK_REGISTRY="' + meson.current_build_dir() / 'registry.bin' + '"'],
    dependencies : [dttcore_dep, gst_dep, gstapp_dep, gstvideo_dep, opencv_dep])
  test('soak-minute', dtt_soak, args : ['--minutes', '1', '--log-interval', '10'],
    suite : 'soak', timeout : 180, depends : dtt_plugin,
    env : {'GST_PLUGIN_PATH' : dtt_plugin_dir, 'GST_REGISTRY_FORK' : 'no'})
endif
