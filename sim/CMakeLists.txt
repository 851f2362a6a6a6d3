# kitt_sim_core: the simulated arm + driver (the arm's engines: kitt's reduced dynamics and ODE;
# safety, momentum observer, simulated human, scenarios) and its FRI plant (the KRC emulator's
# joint model). ODE, Eigen, kitt::core and
# YAML (the scenario files): no LCM (kitt_core_layer, and sim_core_no_lcm_test).
add_library(kitt_sim_core STATIC
  src/arm_world.cpp
  src/fri_plant.cpp
  src/ode_arm.cpp
  src/reduced_arm.cpp
  src/scenario.cpp
  src/sensing.cpp
  src/simulator.cpp)
add_library(kitt::sim_core ALIAS kitt_sim_core)
target_include_directories(kitt_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_sim_core
  PUBLIC kitt::core kitt::fri_emulator PkgConfig::ODE
  PRIVATE yaml-cpp kitt::options)
kitt_core_layer(kitt_sim_core NODE kitt_sim_node)

# kitt_sim_node: the LCM edges of kitt-sim: SimNode (the driver's channels, lockstep and gate)
# and FriSimNode (--fri: the KRC side of FRI toward kitt-fri, SIM_PUSH in).
add_library(kitt_sim_node STATIC
  src/sim_node.cpp
  src/fri_sim_node.cpp)
add_library(kitt::sim_node ALIAS kitt_sim_node)
# kitt::sim: everything (tests and tools that drive the nodes).
add_library(kitt::sim ALIAS kitt_sim_node)
target_link_libraries(kitt_sim_node
  PUBLIC kitt::sim_core kitt::core kitt::codec kitt::lcmtypes kitt::fri_emulator kitt::fri_udp
  PkgConfig::LCM
  PRIVATE kitt::options)

add_executable(kitt-sim src/main.cpp)
kitt_setup_source(src/main.cpp)
target_link_libraries(kitt-sim PRIVATE kitt::bus kitt::sim kitt::config CLI11::CLI11 Threads::Threads kitt::options)
