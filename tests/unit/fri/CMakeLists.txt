kitt_add_test(NAME fri_protocol_test LABEL unit SOURCES protocol_test.cpp LIBS kitt::fri_protocol)
kitt_add_test(NAME fri_driver_test LABEL unit SOURCES driver_test.cpp LIBS kitt::fri_driver)
kitt_add_test(NAME fri_decode_corpus_test LABEL unit SOURCES decode_corpus_test.cpp LIBS kitt::fri_driver)
# The real libFuzzer binary (drivers/fri/CMakeLists.txt builds it when clang can), run for a
# bounded time with a fixed seed (in a KITT_FUZZ tree the fuzz-labelled run of fuzz/ does that).
if(KITT_FRI_FUZZ_BINARY AND NOT KITT_FUZZ)
  add_test(NAME fri_decode_fuzz COMMAND ${KITT_FRI_FUZZ_BINARY} -seed=1 -max_total_time=10
    -rss_limit_mb=1024 -print_final_stats=1)
  set_tests_properties(fri_decode_fuzz PROPERTIES LABELS unit TIMEOUT 60)
endif()
# Built against the driver's core alone: fails to compile if an LCM header is reachable from it.
kitt_add_test(NAME fri_driver_core_no_lcm_test LABEL unit SOURCES core_no_lcm_test.cpp
  LIBS kitt::fri_driver_core)
kitt_add_test(NAME fri_sign_check_test LABEL unit SOURCES sign_check_test.cpp LIBS kitt::fri_driver)
