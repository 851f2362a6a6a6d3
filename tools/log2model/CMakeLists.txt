# kitt-log2model: re-runs the learner over session logs into a store (README.md). The replay
# library is also what the learner replay tests drive.
add_library(kitt_log_replay STATIC log_replay.cpp)
add_library(kitt::log_replay ALIAS kitt_log_replay)
target_include_directories(kitt_log_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_log_replay PUBLIC kitt::learner kitt::lcmtypes PkgConfig::LCM
  PRIVATE kitt::options)

add_executable(kitt-log2model main.cpp)
kitt_setup_source(main.cpp)
target_link_libraries(kitt-log2model PRIVATE kitt::log_replay CLI11::CLI11 kitt::options)
