# The leak check's own test (ASan builds only, where LeakSanitizer runs at exit): the probe must
# pass when it frees everything and fail when it forgets an object of ours, with the suppressions
# scripts/hardening.sh uses.
if not is_variable('dtt_plugin')
  subdir_done()
endif

# The race check's own test (ThreadSanitizer builds only): a real race through GStreamer's threads
# must be reported, a properly ordered read must not.
if get_option('b_sanitize') == 'thread'
  tsan_probe = executable('tsan-probe', 'tsan_probe.cpp', 'tsan_glib_sync.cpp', export_dynamic : true,
    cpp_args : ['-DGST_PLUGINS_DIR="' + gst_dep.get_variable(pkgconfig : 'pluginsdir') + '"'],
    dependencies : [gst_dep])
  tsan_env = environment()
  tsan_env.set('TSAN_OPTIONS', 'halt_on_error=1:suppressions=' + meson.current_source_dir() / 'tsan.supp')
  tsan_env.set('GST_REGISTRY_FORK', 'no')
  tsan_env.set('GST_REGISTRY', meson.current_build_dir() / 'registry.bin')
  foreach mode : ['clean', 'racy']
    test('tsan-probe-' + mode, tsan_probe, args : [mode], env : tsan_env, suite : 'sanitizers',
         should_fail : mode == 'racy', timeout : 60)
  endforeach
endif

if not get_option('b_sanitize').contains('address')
  subdir_done()
endif
leak_probe = executable('leak-probe', 'leak_probe.cpp', dependencies : [dttmeta_dep, dttcore_dep, gst_dep])
leak_env = environment()
leak_env.set('GST_PLUGIN_PATH', dtt_plugin_dir)
leak_env.set('GST_REGISTRY_FORK', 'no')
leak_env.set('GST_REGISTRY', meson.current_build_dir() / 'registry.bin')
leak_env.set('ASAN_OPTIONS', 'detect_leaks=1:halt_on_error=1:fast_unwind_on_malloc=0:malloc_context_size=40')
leak_env.set('G_SLICE', 'always-malloc')
leak_env.set('LSAN_OPTIONS', 'suppressions=' + meson.current_source_dir() / 'lsan.supp' + ':print_suppressions=0')
foreach mode : ['none', 'engine', 'gst']
  test('leak-probe-' + mode, leak_probe, args : [mode], env : leak_env, suite : 'sanitizers',
       should_fail : mode != 'none', depends : dtt_plugin, timeout : 60)
endforeach
