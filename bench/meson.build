subdir('common')
foreach d : ['linemod', 'lmo', 'pipeline']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
