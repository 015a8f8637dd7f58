# The publishing library against a real mosquitto (no GStreamer).
if not is_variable('dttpublish_testing_dep')
  subdir_done()
endif
test('publish', executable('test-publish', 'test_publisher.cpp',
    cpp_args : test_data_args,
    dependencies : [dttpublish_dep, dttpublish_testing_dep, json_dep, gtest_dep]),
  timeout : 120, suite : 'core')
