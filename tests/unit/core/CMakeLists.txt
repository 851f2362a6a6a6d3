kitt_add_test(NAME core_kinematics_test LABEL unit SOURCES kinematics_test.cpp LIBS kitt::core)
kitt_add_test(NAME core_lwr_model_test LABEL unit SOURCES lwr_model_test.cpp LIBS kitt::core)
kitt_add_test(NAME core_urdf_errors_test LABEL unit SOURCES urdf_errors_test.cpp LIBS kitt::core)
kitt_add_test(NAME core_codec_test LABEL unit SOURCES codec_test.cpp LIBS kitt::codec)
kitt_add_test(NAME core_lcm_types_test LABEL unit SOURCES lcm_types_test.cpp
  LIBS kitt::lcmtypes kitt::test_support)
kitt_add_test(NAME core_dynamics_test LABEL unit SOURCES dynamics_test.cpp LIBS kitt::core)
kitt_add_test(NAME core_config_test LABEL unit SOURCES config_test.cpp LIBS kitt::config)
