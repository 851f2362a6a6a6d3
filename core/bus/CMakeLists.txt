# kitt_bus: the LCM edge every process shares (opening the bus). Not math: kitt_core and
# kitt_codec stay free of the LCM runtime; this library is where it enters.
add_library(kitt_bus STATIC src/bus.cpp)
add_library(kitt::bus ALIAS kitt_bus)
target_include_directories(kitt_bus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_bus PUBLIC kitt::core PkgConfig::LCM PRIVATE kitt::options)
