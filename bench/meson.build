subdir('common')
foreach d : ['linemod', 'lmo', 'pipeline', 'cascade', 'refine', 'soak', 'learn', 'rank', 'fleet']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
