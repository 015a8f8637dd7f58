subdir('common')
foreach d : ['linemod', 'lmo', 'pipeline', 'cascade', 'refine', 'soak']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
