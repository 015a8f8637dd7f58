# meson install into a temporary prefix, then examples/app built out of tree against it and run
# with the installed plugin (install_test.sh). Needs the plugin and the tools.
if not (is_variable('dtt_plugin') and tool_targets.has_key('dtt-train'))
  subdir_done()
endif
# Everything meson install installs, built before it (meson test rebuilds only what a test depends on).
install_depends = [dtt_plugin, gst_dtt_lib, gst_dtt_meta_lib]
foreach name, tool : tool_targets
  install_depends += tool
endforeach
if is_variable('gstdtt_mod')
  install_depends += gstdtt_mod
endif
test('install-prefix', find_program('install_test.sh'),
  args : [meson.project_source_root(), meson.project_build_root()],
  depends : install_depends,
  timeout : 300, suite : 'install')
# gst-dtt as another meson project's subproject (configure, then compile against it).
test('install-subproject', find_program('subproject_test.sh'), args : [meson.project_source_root()],
  timeout : 300, suite : 'install')
