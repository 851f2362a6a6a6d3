# kitt_harness: what kitt-session, kitt-soak and the integration tests share to run kitt's
# processes (tools/harness/README.md).
find_package(Threads REQUIRED)
add_library(kitt_harness STATIC
  src/bus_relay.cpp)
add_library(kitt::harness ALIAS kitt_harness)
target_include_directories(kitt_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_harness PUBLIC Threads::Threads PRIVATE kitt::options)
