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
target_compile_definitions(kitt-fri PRIVATE
  KITT_FRI_DEFAULT_URDF="${PROJECT_SOURCE_DIR}/robots/lwr4plus.urdf")

# The KRC emulator: robot side of FRI 1.x with a Plant interface and fault injection.
add_library(kitt_fri_emulator STATIC src/emulator.cpp)
add_library(kitt::fri_emulator ALIAS kitt_fri_emulator)
target_include_directories(kitt_fri_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_emulator PUBLIC kitt::fri_protocol kitt::fri_udp kitt::core PRIVATE kitt::options)

add_executable(kitt-krc-emulator src/emulator_main.cpp)
target_link_libraries(kitt-krc-emulator PRIVATE kitt::fri_emulator CLI11::CLI11 kitt::options)
