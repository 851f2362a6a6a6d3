# Curated session logs (tests/data/replay/) through lcm::LogFile into the learner's node.
# (tsan: the learner node's worker thread behind the replay. Under ASan too: the comparison allows
# the last-bit differences, 1e-9 relative, of an instrumented build; tools/log2model/log_replay.hpp.)
kitt_add_test(NAME learner_replay_test LABEL replay SOURCES learner_replay_test.cpp
  LIBS kitt::log_replay TIMEOUT 300 STAGES tsan)
