# The text forms the tools and the elements read: ranges, spreading lists, object lists, flags.
exe = executable('tools-text', 'test_text.cpp', dependencies : [cli_dep, dttcore_dep, gtest_dep])
test('tools-text', exe, suite : 'tools', timeout : 30)
