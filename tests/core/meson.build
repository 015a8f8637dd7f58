# Engine (gst-core) tests. One executable per area so meson runs them in parallel.
core_test_support = static_library('dtt-core-test-support', 'synthetic.cpp',
  cpp_args : test_data_args, dependencies : [dttcore_dep])

core_tests = {
  'core-simd' : 'test_simd.cpp',
  'core-gradient' : 'test_gradient.cpp',
  'core-matcher' : 'test_matcher.cpp',
  'core-matcher-limits' : 'test_matcher_limits.cpp',
  'core-model-io' : 'test_model_io.cpp',
  'core-color' : 'test_color.cpp',
  'core-nms' : 'test_nms.cpp',
  'core-train' : 'test_train.cpp',
  'core-real-data' : 'test_real_data.cpp',
  'core-nms-overlap' : 'test_nms_overlap.cpp',
  'core-online' : 'test_online.cpp',
  'core-search' : 'test_search.cpp',
  'core-rank' : 'test_rank.cpp',
  'core-proposals' : 'test_proposals.cpp',
  'core-verify' : 'test_verify.cpp',
}
# Tests that also use dtt-eval's library (composites: exact warps and piles of real parts).
core_eval_tests = {
  'core-refine' : 'test_refine.cpp',
  'core-composites' : 'test_composites.cpp',
}
# Every test a second time on the scalar kernels (DTT_SIMD=scalar caps the whole process), so
# the reference path the SIMD kernels are checked against passes the whole suite itself.
scalar_env = test_env  # a copy
scalar_env.set('DTT_SIMD', 'scalar')
foreach name, src : core_tests
  exe = executable(name, src,
    cpp_args : test_data_args,
    link_with : core_test_support,
    dependencies : [dttcore_dep, gtest_dep])
  test(name, exe, env : test_env, suite : 'core', timeout : 120)
  test(name + '-scalar', exe, env : scalar_env, suite : 'core-scalar', timeout : 120)
endforeach
foreach name, src : core_eval_tests
  exe = executable(name, src,
    cpp_args : test_data_args,
    link_with : core_test_support,
    dependencies : [dttcore_dep, dtteval_dep, gtest_dep])
  test(name, exe, env : test_env, suite : 'core', timeout : 120)
  test(name + '-scalar', exe, env : scalar_env, suite : 'core-scalar', timeout : 120)
endforeach
