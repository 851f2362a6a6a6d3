# Message types of package kitt. Generated code goes to the build tree only.
kitt_lcm_types(
  TARGET kitt_lcmtypes
  PACKAGE kitt
  JAR ${CMAKE_BINARY_DIR}/kitt_types.jar
  FILES
    lwr_status_t.lcm
    lwr_command_t.lcm
    lwr_impedance_command_t.lcm
    lwr_fri_state_t.lcm
    sim_push_t.lcm
    sim_obstacle_t.lcm
    sim_world_t.lcm
    sim_gate_t.lcm
    sim_cue_t.lcm
    gripper_command_t.lcm
    teach_command_t.lcm
    teach_reply_t.lcm
    ttc_status_t.lcm
    demonstration_t.lcm
    primitive_t.lcm
    primitive_request_t.lcm
    learner_primitive_status_t.lcm
    learner_status_t.lcm)
add_library(kitt::lcmtypes ALIAS kitt_lcmtypes)
