# libFuzzer targets for the readers that take outside input (tests/fuzz/README.md). Only clang has
# libFuzzer; the project's own libraries get ASan/UBSan from -Db_sanitize at configure time.
fuzz_opt = get_option('fuzzing')
if fuzz_opt.disabled()
  subdir_done()
endif
if cxx.get_id() != 'clang'
  if fuzz_opt.enabled()
    error('-Dfuzzing=enabled needs clang (libFuzzer); the C++ compiler is ' + cxx.get_id() +
          ': configure with CC=clang CXX=clang++')
  endif
  subdir_done()
endif

fuzz_args = ['-fsanitize=fuzzer']
# UBSan reports must fail the replay as ASan's do (by default UBSan reports and goes on).
fuzz_env = environment()
fuzz_env.set('UBSAN_OPTIONS', 'halt_on_error=1:print_stacktrace=1')

# The readers' own files are compiled into each target again, with the target's flags: libFuzzer
# only sees the coverage of code built with -fsanitize=fuzzer, and the project's libraries are
# not (their copies of these files stay unused, the target's objects defining every symbol).
src = meson.project_source_root() / 'gst-core'
model_readers = files(src / 'src/model_io.cpp', src / 'src/model.cpp')
eval_json = files(src / 'eval/src/json_util.cpp')
eval_private = include_directories('../../gst-core/eval/src')

# name : [target source, reader sources, library]; each has its seeds in corpus/<name>/.
fuzz_targets = {
  'fuzz-model-bytes' : ['fuzz_model_bytes.cpp', model_readers, dttcore_dep],
  'fuzz-model-payload' : ['fuzz_model_payload.cpp', model_readers, dttcore_dep],
  'fuzz-detections' : ['fuzz_detections.cpp',
                       [files(src / 'eval/src/detections_io.cpp', src / 'src/detection_json.cpp'), eval_json],
                       dtteval_dep],
  'fuzz-gt-bop' : ['fuzz_gt_bop.cpp', [files(src / 'eval/src/ground_truth.cpp'), eval_json], dtteval_dep],
  'fuzz-gt-vot' : ['fuzz_gt_vot.cpp', [files(src / 'eval/src/ground_truth.cpp', src / 'src/regions.cpp'), eval_json],
                   dtteval_dep],
  'fuzz-gt-json-boxes' : ['fuzz_gt_json_boxes.cpp', [files(src / 'eval/src/ground_truth.cpp'), eval_json],
                          dtteval_dep],
  'fuzz-negative-pool' : ['fuzz_negative_pool.cpp', files(src / 'src/learn/negatives.cpp'), dttcore_dep],
  'fuzz-camera' : ['fuzz_camera.cpp', files(src / 'render/src/camera_io.cpp'), [dttcamera_dep, json_dep]],
  'fuzz-rank-descriptor' : ['fuzz_rank_descriptor.cpp', files(src / 'src/rank.cpp'), dttcore_dep],
}
fuzz_exes = []
foreach name, t : fuzz_targets
  exe = executable(name, t[0], t[1],
    cpp_args : fuzz_args,
    link_args : fuzz_args,
    include_directories : eval_private,
    dependencies : [t[2]])
  fuzz_exes += exe
  # Replays the committed seeds once (-runs=0: no fuzzing), so the suite checks they still pass.
  test(name, exe,
    args : [meson.current_source_dir() / 'corpus' / name, '-runs=0'],
    env : fuzz_env, suite : 'fuzz', timeout : 120)
endforeach
# `ninja -C build-san fuzz` builds only the targets.
alias_target('fuzz', fuzz_exes)

# Not a fuzz target: writes the small real pool the fuzz-negative-pool seeds come from.
executable('fuzz-make-pool-seed', 'make_pool_seed.cpp', dependencies : [dttcore_dep])
