# Command-line programs, one folder each.
tool_targets = {}
subdir('common')
foreach d : ['dtt-train', 'dtt-detect', 'dtt-inspect', 'dtt-eval', 'dtt-render-cutouts', 'dtt-rank']
  if import('fs').exists(d / 'meson.build')
    subdir(d)
  endif
endforeach
