kitt_add_test(NAME sim_physics_test LABEL unit SOURCES sim_physics_test.cpp LIBS kitt::sim)
kitt_add_test(NAME sim_safety_test LABEL unit SOURCES sim_safety_test.cpp LIBS kitt::sim)
kitt_add_test(NAME sim_scenario_test LABEL unit SOURCES sim_scenario_test.cpp LIBS kitt::sim)
