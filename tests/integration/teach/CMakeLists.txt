# kitt-teach against kitt-sim (--rate 1), kitt-controller and kitt-learner over udpm in a private
# network namespace (root, as in CI).
kitt_add_test(NAME teach_process_test LABEL integration SOURCES teach_process_test.cpp
  LIBS kitt::fault_support TIMEOUT 180)
add_dependencies(teach_process_test kitt-sim kitt-controller kitt-learner kitt-teach)
# The README's operator session (teach, five demonstrations, fit, execute, correct, stop) with
# kitt-teach only, the operator's hand being SIM_PUSH; same set-up (teach_process.hpp).
kitt_add_test(NAME operator_session_test LABEL integration SOURCES operator_session_test.cpp
  LIBS kitt::harness kitt::test_support TIMEOUT 240)
add_dependencies(operator_session_test kitt-sim kitt-controller kitt-learner kitt-teach)
# kitt-teach session on a pseudo-terminal (forkpty), udpm in a private network namespace: the
# live status prompt, Esc as STOP, the arrow keys, quit.
kitt_add_test(NAME teach_session_terminal_test LABEL integration
  SOURCES session_terminal_test.cpp LIBS kitt::harness kitt::test_support util TIMEOUT 120)
add_dependencies(teach_session_terminal_test kitt-teach)
