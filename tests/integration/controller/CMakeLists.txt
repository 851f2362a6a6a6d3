kitt_add_test(NAME controller_sim_test LABEL integration SOURCES controller_sim_test.cpp
  LIBS kitt::controller kitt::sim TIMEOUT 180)
