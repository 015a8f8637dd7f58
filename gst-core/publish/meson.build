# Publishing detection records to a broker: MQTT (libmosquitto) always, Kafka (librdkafka) when
# the library is there. Internal to the plugin, bench/fleet and the tests; not installed, so
# the engine's shared library does not depend on either broker library.
mosquitto_dep = dependency('libmosquitto', required : get_option('mqtt'))
rdkafka_dep = dependency('rdkafka', required : get_option('kafka'))
if not mosquitto_dep.found()
  message('dttpublish not built: no libmosquitto (libmosquitto-dev, or -Dmqtt=disabled)')
  subdir_done()
endif
publish_args = []
publish_src = ['src/publisher.cpp', 'src/mqtt.cpp']
publish_deps = [mosquitto_dep, thread_dep]
if rdkafka_dep.found()
  publish_args += '-DDTT_HAVE_KAFKA'
  publish_src += 'src/kafka.cpp'
  publish_deps += rdkafka_dep
endif
dttpublish_inc = include_directories('include')
dttpublish_lib = static_library('dttpublish', publish_src,
  cpp_args : publish_args,
  include_directories : dttpublish_inc,
  dependencies : publish_deps,
  pic : true)
dttpublish_dep = declare_dependency(link_with : dttpublish_lib, include_directories : dttpublish_inc,
  dependencies : publish_deps, compile_args : publish_args)

# A real broker and a subscriber for the tests and bench/fleet.
dttpublish_testing_lib = static_library('dttpublish-testing', 'testing/mqtt_testing.cpp',
  dependencies : [mosquitto_dep, thread_dep])
dttpublish_testing_dep = declare_dependency(link_with : dttpublish_testing_lib,
  include_directories : include_directories('testing'), dependencies : [mosquitto_dep, thread_dep])
