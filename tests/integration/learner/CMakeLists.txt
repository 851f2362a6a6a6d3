kitt_add_test(NAME learner_cli_test LABEL integration SOURCES cli_test.cpp
  LIBS kitt::learner TIMEOUT 120)
add_dependencies(learner_cli_test kitt-learn)
