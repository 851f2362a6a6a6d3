kitt_add_test(NAME controller_ttc_test LABEL unit SOURCES ttc_test.cpp LIBS kitt::controller)
kitt_add_test(NAME controller_ik_test LABEL unit SOURCES prioritized_ik_test.cpp
  LIBS kitt::controller)
kitt_add_test(NAME controller_force_test LABEL unit SOURCES force_estimation_test.cpp
  LIBS kitt::controller)
kitt_add_test(NAME controller_step_test LABEL unit SOURCES controller_test.cpp
  LIBS kitt::controller)
kitt_add_test(NAME controller_smoothness_test LABEL unit SOURCES transition_smoothness_test.cpp
  LIBS kitt::controller)
# Built against the core alone: fails to compile if an LCM header is reachable from it.
kitt_add_test(NAME controller_core_no_lcm_test LABEL unit SOURCES core_no_lcm_test.cpp
  LIBS kitt::controller_core)
# core/operator_params (what the operator tools check before sending) = the controller's limits.
kitt_add_test(NAME controller_operator_params_test LABEL unit SOURCES operator_params_test.cpp
  LIBS kitt::controller)
