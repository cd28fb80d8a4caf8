mrs_test(test_sim SOURCES tests/test_sim.c MODULES sim TIMEOUT 600)
mrs_test(test_sim_road SOURCES tests/test_sim_road.c MODULES sim TIMEOUT 120)
