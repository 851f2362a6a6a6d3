# kitt-info: loads a robot description and prints its chain (joints, limits, masses, the tip at
# the home pose). Used by `./kitt demo` until the simulated teaching session exists.
add_executable(kitt-info info_main.cpp)
target_link_libraries(kitt-info PRIVATE kitt::core CLI11::CLI11 kitt::options)

# kitt-session: runs the teaching scenarios end to end (process supervision, phases, logs).
add_executable(kitt-session
  session/main.cpp
  session/multicast.cpp
  session/process_group.cpp
  session/session.cpp)
target_link_libraries(kitt-session PRIVATE kitt::core kitt::lcmtypes PkgConfig::LCM yaml-cpp
  CLI11::CLI11 kitt::options)
target_compile_definitions(kitt-session PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
