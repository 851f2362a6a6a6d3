# kitt_harness: what kitt-session, kitt-soak and the integration tests share to run kitt's
# processes (tools/harness/README.md).
find_package(Threads REQUIRED)
add_library(kitt_harness STATIC
  src/bus_monitor.cpp
  src/bus_relay.cpp
  src/child.cpp
  src/netns.cpp)
add_library(kitt::harness ALIAS kitt_harness)
target_include_directories(kitt_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_harness PUBLIC kitt::core kitt::lcmtypes PkgConfig::LCM Threads::Threads
  PRIVATE kitt::codec kitt::options)

# kitt-netns: runs a command in a private network namespace with udpm on loopback (root), for
# the shell-driven tests.
add_executable(kitt-netns src/netns_main.cpp)
kitt_setup_source(src/netns_main.cpp)
target_link_libraries(kitt-netns PRIVATE kitt::harness kitt::options)
set_target_properties(kitt-netns PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# kitt_harness_fri: kitt-fri's node and the KRC emulator in lockstep (tests only: it links the
# driver and the emulator).
if(TARGET kitt::fri_driver AND TARGET kitt::fri_emulator)
  add_library(kitt_harness_fri STATIC src/fri_lockstep.cpp)
  add_library(kitt::harness_fri ALIAS kitt_harness_fri)
  target_link_libraries(kitt_harness_fri PUBLIC kitt::harness kitt::fri_driver kitt::fri_emulator
    PRIVATE kitt::options)
endif()
