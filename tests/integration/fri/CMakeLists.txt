# In-process (driver node and KRC emulator over loopback UDP, their threads): both sanitizer stages.
kitt_add_test(NAME fri_driver_emulator_test LABEL integration SOURCES driver_emulator_test.cpp
  LIBS kitt::harness_fri TIMEOUT 120 STAGES asan tsan)
# Joint impedance (strategy 30) against the emulator, in lockstep with a simulated host clock.
kitt_add_test(NAME fri_impedance_emulator_test LABEL integration SOURCES impedance_emulator_test.cpp
  LIBS kitt::harness_fri TIMEOUT 120 STAGES asan)
# Teaching in gravity compensation: controller -> kitt-fri (strategy 30) -> KRC emulator ->
# the simulated arm in torque mode, in lockstep; the admittance fallback for comparison.
kitt_add_test(NAME fri_gravity_teach_test LABEL integration SOURCES gravity_teach_test.cpp
  LIBS kitt::harness_fri kitt::fault_support kitt::controller kitt::sim TIMEOUT 120)
# docs/real-robot.md's runbook, steps 4-10, against kitt-krc-emulator: processes over UDP and
# udpm in a private network namespace (root).
kitt_add_test(NAME fri_runbook_test LABEL integration SOURCES runbook_test.cpp
  LIBS kitt::harness kitt::lcmtypes PkgConfig::LCM TIMEOUT 180)
add_dependencies(fri_runbook_test kitt-fri kitt-krc-emulator kitt-controller)
