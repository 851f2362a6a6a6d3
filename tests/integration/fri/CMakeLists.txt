# In-process (driver node and KRC emulator over loopback UDP, their threads): both sanitizer stages.
kitt_add_test(NAME fri_driver_emulator_test LABEL integration SOURCES driver_emulator_test.cpp
  LIBS kitt::harness_fri TIMEOUT 120 STAGES asan tsan)
