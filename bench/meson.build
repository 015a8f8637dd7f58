subdir('common')
foreach d : ['linemod', 'lmo', 'pipeline', 'cascade', 'refine', 'soak', 'learn']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
