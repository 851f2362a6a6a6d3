# The teaching session end to end: kitt-session runs kitt-sim (lockstep), kitt-controller,
# kitt-learner and lcm-logger over UDP multicast inside a private network namespace (root).
kitt_add_test(NAME session_test LABEL integration SOURCES session_test.cpp
  LIBS kitt::lcmtypes PkgConfig::LCM TIMEOUT 600)
add_dependencies(session_test kitt-session kitt-sim kitt-controller kitt-learner kitt-logger)

# Two runs of batch + ee-refine at the same time give the same messages (gated lockstep).
kitt_add_test(NAME session_reproducible_test LABEL integration SOURCES reproducible_test.cpp
  LIBS kitt::lcmtypes PkgConfig::LCM TIMEOUT 600)
add_dependencies(session_reproducible_test kitt-session kitt-sim kitt-controller kitt-learner
  kitt-logger)
