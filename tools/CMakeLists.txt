# kitt-info: loads a robot description and prints its chain (joints, limits, masses, the tip at
# the home pose). Used by `./kitt demo` until the simulated teaching session exists.
add_executable(kitt-info info_main.cpp)
target_link_libraries(kitt-info PRIVATE kitt::core CLI11::CLI11 kitt::options)

# kitt-session: runs the teaching scenarios end to end (process supervision, phases, logs).
add_library(kitt_session STATIC
  session/multicast.cpp
  session/process_group.cpp
  session/session.cpp)
add_library(kitt::session ALIAS kitt_session)
target_include_directories(kitt_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/session)
target_link_libraries(kitt_session PUBLIC kitt::core kitt::lcmtypes PkgConfig::LCM yaml-cpp
  PRIVATE kitt::options)
add_executable(kitt-session session/main.cpp)
target_link_libraries(kitt-session PRIVATE kitt::session CLI11::CLI11 kitt::options)
target_compile_definitions(kitt-session PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
