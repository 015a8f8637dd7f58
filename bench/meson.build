subdir('common')
foreach d : ['linemod', 'lmo', 'pipeline', 'cascade', 'refine']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
