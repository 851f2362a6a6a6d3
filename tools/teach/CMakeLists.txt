# kitt-teach: the operator's tool (tools/teach/README.md). kitt_teach holds the logic (teach.hpp:
# words -> request, replies -> exit code, pure) and the LCM side (teach_node.hpp); main only
# parses options.
pkg_check_modules(READLINE REQUIRED IMPORTED_TARGET readline)
add_library(kitt_teach STATIC teach.cpp teach_node.cpp session.cpp script.cpp)
add_library(kitt::teach ALIAS kitt_teach)
target_include_directories(kitt_teach PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_teach PUBLIC kitt::core kitt::lcmtypes PkgConfig::LCM
  PRIVATE kitt::codec PkgConfig::READLINE kitt::options)
add_executable(kitt-teach main.cpp)
target_link_libraries(kitt-teach PRIVATE kitt::bus kitt::teach CLI11::CLI11 kitt::options)
