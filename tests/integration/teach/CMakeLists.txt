# kitt-teach against kitt-sim (--rate 1), kitt-controller and kitt-learner over udpm in a private
# network namespace (root, as in CI).
kitt_add_test(NAME teach_process_test LABEL integration SOURCES teach_process_test.cpp
  LIBS kitt::fault_support TIMEOUT 180)
add_dependencies(teach_process_test kitt-sim kitt-controller kitt-learner kitt-teach)
