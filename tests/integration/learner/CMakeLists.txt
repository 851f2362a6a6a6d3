# (tsan: kitt-learn as a child process)
kitt_add_test(NAME learner_cli_test LABEL integration SOURCES cli_test.cpp
  LIBS kitt::learner TIMEOUT 120 STAGES tsan)
add_dependencies(learner_cli_test kitt-learn)
# Runs kitt-learner on a lossless bus in a private network namespace (needs root, as in CI).
kitt_add_test(NAME learner_process_test LABEL integration SOURCES process_test.cpp
  LIBS kitt::learner kitt::harness TIMEOUT 180 STAGES tsan)
add_dependencies(learner_process_test kitt-learner)
