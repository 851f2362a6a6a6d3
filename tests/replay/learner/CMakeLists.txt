# Curated session logs (tests/data/replay/) through lcm::LogFile into the learner's node.
kitt_add_test(NAME learner_replay_test LABEL replay SOURCES learner_replay_test.cpp
  LIBS kitt::log_replay TIMEOUT 300)
