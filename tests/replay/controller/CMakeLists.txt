kitt_add_test(NAME controller_replay_test LABEL replay SOURCES controller_replay_test.cpp
  LIBS kitt::controller kitt::sim)
