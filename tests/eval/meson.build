# dtt-eval: metrics, matching, readers, the real LM-O GT, and the built tool.
eval_test_args = test_data_args + ['-DDTT_EVAL_EXE="' + tool_targets['dtt-eval'].full_path() + '"']
test_eval = executable('test-eval',
  'test_metrics.cpp', 'test_evaluate.cpp', 'test_readers.cpp', 'test_lmo.cpp', 'test_tool.cpp',
  cpp_args : eval_test_args,
  dependencies : [dtteval_dep, gtest_dep])
test('eval', test_eval, env : test_env, depends : tool_targets['dtt-eval'], timeout : 120, suite : 'eval')
