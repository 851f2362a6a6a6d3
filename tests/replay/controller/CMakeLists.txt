# The controller against its recorded behaviour (tests/data/replay/controller.lcmlog, written by
# controller_replay_record: tests/data/replay/README.md).
add_library(kitt_controller_recorded_session STATIC recorded_session.cpp)
target_link_libraries(kitt_controller_recorded_session
  PUBLIC kitt::controller kitt::sim kitt::test_support PkgConfig::LCM PRIVATE kitt::options)
add_executable(controller_replay_record record_main.cpp)
target_link_libraries(controller_replay_record PRIVATE kitt_controller_recorded_session
  kitt::options)
set_target_properties(controller_replay_record PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
kitt_add_test(NAME controller_replay_test LABEL replay
  SOURCES recorded_behaviour_test.cpp LIBS kitt_controller_recorded_session)
