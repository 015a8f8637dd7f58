subdir('common')
foreach d : ['linemod', 'lmo', 'pipeline', 'cascade']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
