if import('fs').exists('dtt/meson.build')
  subdir('dtt')
endif
