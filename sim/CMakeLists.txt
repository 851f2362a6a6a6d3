# kitt_sim: the simulated arm + driver (ODE world, safety, momentum observer, simulated human,
# scenarios), its LCM node and its FRI plant (the KRC emulator's joint model, for kitt-sim --fri);
# kitt-sim: the executable.
add_library(kitt_sim STATIC
  src/fri_plant.cpp
  src/ode_arm.cpp
  src/scenario.cpp
  src/sim_node.cpp
  src/simulator.cpp)
add_library(kitt::sim ALIAS kitt_sim)
target_include_directories(kitt_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_sim
  PUBLIC kitt::core kitt::codec kitt::lcmtypes kitt::fri_emulator PkgConfig::ODE PkgConfig::LCM
  PRIVATE yaml-cpp kitt::options)

add_executable(kitt-sim src/main.cpp)
kitt_setup_source(src/main.cpp)
target_link_libraries(kitt-sim PRIVATE kitt::bus kitt::sim kitt::config CLI11::CLI11 Threads::Threads kitt::options)
