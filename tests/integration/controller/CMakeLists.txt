kitt_add_test(NAME controller_sim_test LABEL integration SOURCES controller_sim_test.cpp
  LIBS kitt::controller kitt::sim TIMEOUT 180)
kitt_add_test(NAME controller_node_test LABEL integration SOURCES controller_node_test.cpp
  LIBS kitt::controller STAGES asan)
kitt_add_test(NAME controller_exe_test LABEL integration SOURCES controller_exe_test.cpp
  LIBS kitt::harness TIMEOUT 120)
add_dependencies(controller_exe_test kitt-controller kitt-sim)
# The teaching loop (sim, controller and learner nodes, lockstep) on robots/test_arm7.urdf under
# Drake's channel names IIWA_STATUS / IIWA_COMMAND.
kitt_add_test(NAME other_arm_loop_test LABEL integration SOURCES other_arm_loop_test.cpp
  LIBS kitt::controller kitt::sim kitt::learner kitt::config TIMEOUT 180)
