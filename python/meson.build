# The gstdtt Python module (pybind11): models, training from images and meshes, detection with
# dtt-detect's records, and dtt-eval's scoring, on numpy arrays. Optional: -Dpython=disabled skips
# it, auto builds it where Python's headers and pybind11 are found.
if get_option('python').disabled()
  subdir_done()
endif
py_mod = import('python')
# The module needs numpy at run time (its arrays), and so do the tests. The system's Python
# (Debian: python3-numpy) comes first: the install folders, the Debian package, gst-python and the
# scripts that check the installed module are all for it, not for a version manager's python3
# earlier on PATH. Elsewhere, the first python3 on PATH that has numpy.
py = py_mod.find_installation('/usr/bin/python3', modules : ['numpy'], required : false)
if not py.found()
  py = py_mod.find_installation('python3', modules : ['numpy'], required : get_option('python'))
endif
pybind11_dep = dependency('pybind11', version : '>= 2.6', required : get_option('python'))
python_dep = py.found() ? py.dependency(required : get_option('python')) : dependency('', required : false)

if py.found() and pybind11_dep.found() and python_dep.found()
  gstdtt_args = ['-DDTT_VERSION="' + meson.project_version() + '"']
  if is_variable('dttrender_dep')
    # Training from meshes and dtt-eval's MSPD / ADD(-S) (mesh points) need the render library.
    gstdtt_args += '-DDTT_HAVE_RENDER=1'
  endif

  # Where `meson install` puts the module. Meson takes Debian's deb_system scheme
  # (lib/python3/dist-packages under the prefix): right for prefix /usr, but Debian's interpreter
  # reads /usr/local/lib/python3.X/dist-packages, not /usr/local/lib/python3/dist-packages, so
  # outside /usr the module goes to lib/python3.X/dist-packages there (what pip uses for
  # /usr/local). -Dpython.platlibdir=DIR overrides both.
  gstdtt_install_dir = py.get_install_dir()
  if get_option('python.platlibdir') == '' and get_option('prefix') != '/usr'
    debian_scheme = run_command(py, '-c',
      'import sysconfig; print("deb_system" in sysconfig.get_scheme_names())', check : false)
    if debian_scheme.returncode() == 0 and debian_scheme.stdout().strip() == 'True'
      gstdtt_install_dir = get_option('prefix') / 'lib' / ('python' + py.language_version()) / 'dist-packages'
    endif
  endif

  # Outside /usr the module finds the engine library relative to itself when both sit under the
  # prefix (so that a staged or moved install tree works), else by the prefix's libdir.
  gstdtt_rpath = dtt_install_rpath
  prefix_slash = get_option('prefix') + '/'
  if not dtt_system_prefix and not dtt_libdir.startswith('/') and gstdtt_install_dir.startswith(prefix_slash)
    gstdtt_rpath = '$ORIGIN'
    foreach part : gstdtt_install_dir.replace(prefix_slash, '').split('/')
      gstdtt_rpath += '/..'
    endforeach
    gstdtt_rpath += '/' + dtt_libdir
  endif

  gstdtt_mod = py.extension_module('gstdtt',
    'module.cpp', 'convert.cpp', 'model.cpp', 'evaluate.cpp',
    dependencies : [gst_dtt_dep, json_dep, pybind11_dep, python_dep],
    cpp_args : gstdtt_args,
    gnu_symbol_visibility : 'hidden',
    install : true,
    install_dir : gstdtt_install_dir,
    install_tag : 'python-runtime',
    install_rpath : gstdtt_rpath)

  # The module's tests: unittest on the module as built, with the real data ($DTT_DATA, default
  # ../shared/data) and dtt-detect to compare against.
  if get_option('tests').allowed()
    gstdtt_test_env = environment()
    gstdtt_test_env.set('DTT_DATA_DEFAULT', dtt_data_default)
    gstdtt_test_env.prepend('PYTHONPATH', meson.current_build_dir())
    gstdtt_test_depends = [gstdtt_mod]
    if tool_targets.has_key('dtt-detect')
      gstdtt_test_env.set('DTT_DETECT', tool_targets['dtt-detect'].full_path())
      gstdtt_test_depends += tool_targets['dtt-detect']
    endif
    test('python-gstdtt', py,
      args : ['-m', 'unittest', '-v', 'test_gstdtt'],
      workdir : meson.project_source_root() / 'tests' / 'python',
      env : gstdtt_test_env,
      depends : gstdtt_test_depends,
      suite : 'python',
      timeout : 300)
  endif
endif
