# In-process node tests run in the asan stage as well (the process tests below do not).
kitt_add_test(NAME sim_node_test LABEL integration SOURCES sim_node_test.cpp LIBS kitt::sim
  STAGES asan)

# The executable tests run kitt-sim and a small commander process in private network namespaces.
add_executable(sim_commander sim_commander_main.cpp)
target_link_libraries(sim_commander PRIVATE kitt::core kitt::lcmtypes PkgConfig::LCM kitt::options)
set_target_properties(sim_commander PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
kitt_add_test(NAME sim_exe_test LABEL integration SOURCES sim_exe_test.cpp LIBS kitt::harness TIMEOUT 120)
add_dependencies(sim_exe_test kitt-sim sim_commander)

# kitt-sim's FRI plant + the KRC emulator against kitt-fri's node over loopback UDP.
kitt_add_test(NAME sim_fri_test LABEL integration SOURCES sim_fri_test.cpp
  LIBS kitt::sim kitt::harness_fri TIMEOUT 60)
add_dependencies(sim_fri_test kitt-sim)
