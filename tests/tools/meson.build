# The text forms the tools and the elements read: ranges, spreading lists, object lists, flags.
exe = executable('tools-text', 'test_text.cpp', dependencies : [cli_dep, dttcore_dep, gtest_dep])
test('tools-text', exe, suite : 'tools', timeout : 30)

# The ranking network's training script, a few steps end to end, and the result in dtt-rank.
if tool_targets.has_key('dtt-render-cutouts')
  test('rank-train-tiny', find_program('rank_train_tiny.sh'),
    args : [tool_targets['dtt-render-cutouts'], tool_targets['dtt-rank']],
    env : test_env, suite : 'tools', timeout : 300)
endif

# dtt-rank's command line with the committed network.
test('dtt-rank-cli', find_program('dtt_rank_cli.sh'),
  args : [tool_targets['dtt-rank'], tool_targets['dtt-train'], tool_targets['dtt-detect']],
  env : test_env, suite : 'tools', timeout : 120)
