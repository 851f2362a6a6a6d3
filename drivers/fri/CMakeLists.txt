# kitt-fri: the LWR 4+ driver over FRI 1.x, and the KRC emulator (robot side of the protocol).

# The wire codec and the order conversions. protocol.cpp uses the standard library only, so the
# libFuzzer target can build it on its own with clang.
add_library(kitt_fri_protocol STATIC
  src/protocol.cpp
  src/conversions.cpp)
add_library(kitt::fri_protocol ALIAS kitt_fri_protocol)
target_include_directories(kitt_fri_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_protocol PUBLIC kitt::core PRIVATE kitt::options)

# IPv4 UDP socket shared by the driver and the emulator.
add_library(kitt_fri_udp STATIC src/udp.cpp)
add_library(kitt::fri_udp ALIAS kitt_fri_udp)
target_include_directories(kitt_fri_udp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_udp PUBLIC kitt::core PRIVATE kitt::options)

# The driver: pure step function and command admission (driver.cpp), and the node that owns the
# FRI socket and the LCM edge (fri_node.cpp).
add_library(kitt_fri_driver STATIC
  src/driver.cpp
  src/fri_node.cpp)
add_library(kitt::fri_driver ALIAS kitt_fri_driver)
target_include_directories(kitt_fri_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_driver
  PUBLIC kitt::fri_protocol kitt::fri_udp kitt::codec kitt::core kitt::lcmtypes PkgConfig::LCM
  PRIVATE kitt::options)

add_executable(kitt-fri src/fri_main.cpp)
target_link_libraries(kitt-fri PRIVATE kitt::fri_driver CLI11::CLI11 kitt::options)
