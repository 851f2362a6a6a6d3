# kitt-console (tools/console/README.md): the bridge from the bus to the browser and its page.
#
# kitt_console_core: the logic without I/O (inbox, model, JSON, decimation); always built, with
# its unit tests.
add_library(kitt_console_core STATIC console_core.cpp)
add_library(kitt::console_core ALIAS kitt_console_core)
target_include_directories(kitt_console_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_console_core PUBLIC kitt::lcmtypes nlohmann_json::nlohmann_json
  PRIVATE kitt::codec kitt::core kitt::options)

