detect_deps = [gst_dtt_dep, cli_dep, json_dep]
detect_args = []
# --camera reads intrinsics files with the render module's small camera reader.
if is_variable('dttcamera_dep')
  detect_args += '-DDTT_HAVE_CAMERA_IO=1'
endif
dtt_detect = executable('dtt-detect', 'main.cpp', dependencies : detect_deps, cpp_args : detect_args, install : true,
  install_rpath : dtt_tool_rpath)
tool_targets += {'dtt-detect' : dtt_detect}
