# The teaching session end to end: kitt-session runs kitt-sim (lockstep), kitt-controller,
# kitt-learner and kitt-logger on kitt-session's lossless bus (--relay: LCM tcpq on 127.0.0.1)
# inside a private network namespace (root).
# ThePapersClaimsHold runs kitt-report (tools/report/claims.py, the claims oracle) on the logs;
# BrokenSessionsFailTheirClaims runs claims_broken_test.py from the session's stores;
# TwoRunsGiveTheSameMessages compares batch + ee-refine with a second run made at the same time.
kitt_add_test(NAME session_test LABEL integration SOURCES session_test.cpp
  LIBS kitt::lcmtypes PkgConfig::LCM nlohmann_json::nlohmann_json TIMEOUT 900)
add_dependencies(session_test kitt-session kitt-sim kitt-controller kitt-learner kitt-logger)
# The longest test (two sessions at once, ~200 s on two cores) first, so that the others run
# beside it; without COST a clean tree (no CTestCostData.txt yet) starts it in the order added.
set_tests_properties(session_test PROPERTIES COST 10000)
# The same scenarios with the realistic sensing of their sensing blocks (./kitt demo's default),
# and a batch session without the tare beside it.
kitt_add_test(NAME session_realistic_test LABEL integration SOURCES session_realistic_test.cpp
  LIBS kitt::lcmtypes PkgConfig::LCM nlohmann_json::nlohmann_json TIMEOUT 900)
add_dependencies(session_realistic_test kitt-session kitt-sim kitt-controller kitt-learner)
set_tests_properties(session_realistic_test PROPERTIES COST 9000)
# kitt-session --robot fri-sim: the phases against kitt-fri with kitt-sim --fri as the KRC.
kitt_add_test(NAME session_fri_test LABEL integration SOURCES session_fri_test.cpp
  LIBS kitt::lcmtypes PkgConfig::LCM TIMEOUT 300)
add_dependencies(session_fri_test kitt-session kitt-sim kitt-fri kitt-controller kitt-learner)
