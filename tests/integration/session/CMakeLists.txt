# The teaching session end to end: kitt-session runs kitt-sim (lockstep), kitt-controller,
# kitt-learner and lcm-logger over UDP multicast inside a private network namespace (root).
kitt_add_test(NAME session_batch_test LABEL integration SOURCES batch_session_test.cpp
  LIBS kitt::lcmtypes PkgConfig::LCM TIMEOUT 400)
add_dependencies(session_batch_test kitt-session kitt-sim kitt-controller kitt-learner)
