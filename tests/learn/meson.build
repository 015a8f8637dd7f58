# Discriminative training (DTT): negatives, and the learning stages built on them.
foreach name, src : {'learn-negatives' : 'test_negatives.cpp', 'learn-feature-svm' : 'test_feature_svm.cpp',
                     'learn-dtt-train' : 'test_dtt_train.cpp', 'learn-dtt-opt' : 'test_dtt_opt.cpp'}
  exe = executable(name, src, cpp_args : test_data_args, link_with : core_test_support,
    dependencies : [dttcore_dep, gtest_dep, zlib_dep])
  test(name, exe, env : test_env, suite : 'learn', timeout : 120, depends : [tool_targets['dtt-train'], tool_targets['dtt-inspect']])
endforeach
