# kitt_codec: LCM messages <-> core structs, with validation. Needs the generated headers only
# (lcm_coretypes.h), not the LCM runtime.
add_library(kitt_codec STATIC src/codec.cpp src/teach_reply.cpp)
add_library(kitt::codec ALIAS kitt_codec)
target_include_directories(kitt_codec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_codec PUBLIC kitt::core kitt::lcmtypes PRIVATE kitt::options)
