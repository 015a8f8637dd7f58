# Each test area has its own folder; the tests there read the real data from $DTT_DATA,
# defaulting to ../shared/data beside the project.
test_env = environment()
test_env.set('DTT_DATA_DEFAULT', dtt_data_default)
test_data_args = ['-DDTT_DATA_DEFAULT="' + dtt_data_default + '"',
                  '-DDTT_SOURCE_ROOT="' + meson.project_source_root() + '"',
                  '-DDTT_BUILD_ROOT="' + meson.project_build_root() + '"']
foreach d : ['core', 'learn', 'eval', 'render', 'tools', 'gst', 'fuzz', 'sanitizers', 'install', 'publish']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
