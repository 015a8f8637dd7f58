# The fleet simulation: 100 publishers against a local mosquitto (run it by hand, see
# fleet_sim.cpp and docs/SCALING.md).
if is_variable('dttpublish_testing_dep')
  executable('dtt-bench-fleet', 'fleet_sim.cpp', dependencies : [dttpublish_dep, dttpublish_testing_dep, json_dep])
endif
