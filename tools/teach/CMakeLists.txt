# kitt-teach: the operator's tool (tools/teach/README.md). kitt_teach_core holds the logic
# (teach.hpp: words -> request -> TEACH_COMMAND, replies -> outcome; pure, shared with
# kitt-console's panel); kitt_teach the LCM side (teach_node.hpp), the interactive session and
# scripts (script.hpp); main only parses options.
pkg_check_modules(READLINE REQUIRED IMPORTED_TARGET readline)
add_library(kitt_teach_core STATIC teach.cpp)
add_library(kitt::teach_core ALIAS kitt_teach_core)
target_include_directories(kitt_teach_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_teach_core PUBLIC kitt::lcmtypes PRIVATE kitt::codec kitt::options)
add_library(kitt_teach STATIC teach_node.cpp session.cpp script.cpp)
add_library(kitt::teach ALIAS kitt_teach)
target_link_libraries(kitt_teach PUBLIC kitt::teach_core kitt::core kitt::lcmtypes PkgConfig::LCM
  PRIVATE kitt::codec PkgConfig::READLINE kitt::options)
add_executable(kitt-teach main.cpp)
kitt_setup_source(main.cpp)
target_link_libraries(kitt-teach PRIVATE kitt::bus kitt::teach CLI11::CLI11 kitt::options)
