# kitt-fri: the LWR 4+ driver over FRI 1.x, and the KRC emulator (robot side of the protocol).

# The wire codec and the order conversions. protocol.cpp uses the standard library only, so the
# libFuzzer target can build it on its own with clang.
add_library(kitt_fri_protocol STATIC
  src/protocol.cpp
  src/conversions.cpp)
add_library(kitt::fri_protocol ALIAS kitt_fri_protocol)
target_include_directories(kitt_fri_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_protocol PUBLIC kitt::core PRIVATE kitt::options)

# The driver logic: pure step function, command admission, parameters from the URDF.
add_library(kitt_fri_driver STATIC
  src/driver.cpp)
add_library(kitt::fri_driver ALIAS kitt_fri_driver)
target_include_directories(kitt_fri_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_driver PUBLIC kitt::fri_protocol kitt::codec kitt::core PRIVATE kitt::options)
