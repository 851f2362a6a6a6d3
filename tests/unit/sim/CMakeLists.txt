kitt_add_test(NAME sim_physics_test LABEL unit SOURCES sim_physics_test.cpp LIBS kitt::sim)
kitt_add_test(NAME sim_safety_test LABEL unit SOURCES sim_safety_test.cpp LIBS kitt::sim)
kitt_add_test(NAME sim_scenario_test LABEL unit SOURCES sim_scenario_test.cpp LIBS kitt::sim)
# Built against the core alone: fails to compile if an LCM header is reachable from it.
kitt_add_test(NAME sim_core_no_lcm_test LABEL unit SOURCES core_no_lcm_test.cpp
  LIBS kitt::sim_core)
kitt_add_test(NAME sim_engines_test LABEL unit SOURCES sim_engines_test.cpp LIBS kitt::sim)
kitt_add_test(NAME sim_sensing_test LABEL unit SOURCES sim_sensing_test.cpp LIBS kitt::sim)
