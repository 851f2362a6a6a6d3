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

# kitt_fri_driver_core: the driver's pure step function and command admission (driver.cpp) on
# plain structs; the wire codec and kitt::core only, no LCM (kitt_core_layer, and
# fri_driver_core_no_lcm_test).
add_library(kitt_fri_driver_core STATIC src/driver.cpp src/sign_check.cpp)
add_library(kitt::fri_driver_core ALIAS kitt_fri_driver_core)
target_include_directories(kitt_fri_driver_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_driver_core PUBLIC kitt::fri_protocol kitt::core
  PRIVATE kitt::options)
kitt_core_layer(kitt_fri_driver_core NODE kitt_fri_node)

# kitt_fri_node: the node that owns the FRI socket and the LCM edge (fri_node.cpp).
add_library(kitt_fri_node STATIC src/fri_node.cpp)
add_library(kitt::fri_node ALIAS kitt_fri_node)
# kitt::fri_driver: everything (tests and tools that drive the node).
add_library(kitt::fri_driver ALIAS kitt_fri_node)
target_link_libraries(kitt_fri_node
  PUBLIC kitt::fri_driver_core kitt::fri_protocol kitt::fri_udp kitt::codec kitt::core
  kitt::lcmtypes PkgConfig::LCM
  PRIVATE kitt::options)

add_executable(kitt-fri src/fri_main.cpp)
kitt_setup_source(src/fri_main.cpp)
target_link_libraries(kitt-fri PRIVATE kitt::bus kitt::fri_driver kitt::config CLI11::CLI11
  kitt::options)

# The KRC emulator: robot side of FRI 1.x with a Plant interface and fault injection.
add_library(kitt_fri_emulator STATIC src/emulator.cpp)
add_library(kitt::fri_emulator ALIAS kitt_fri_emulator)
target_include_directories(kitt_fri_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_fri_emulator PUBLIC kitt::fri_protocol kitt::fri_udp kitt::core PRIVATE kitt::options)

add_executable(kitt-krc-emulator src/emulator_main.cpp)
kitt_setup_source(src/emulator_main.cpp)
target_link_libraries(kitt-krc-emulator PRIVATE kitt::fri_emulator CLI11::CLI11 kitt::options)

# libFuzzer target for the datagram decoders.
# - KITT_FUZZ=ON with CMAKE_CXX_COMPILER=clang++: built as a normal target of the clang tree.
# - Otherwise, with KITT_FRI_FUZZ_TEST (on unless the ci preset) and a clang++ with libFuzzer on
#   the machine (Debian: clang + libclang-rt-14-dev), it is built on the side with that clang++
#   (protocol.cpp needs only the standard library), and tests run it for a bounded time.
option(KITT_FUZZ "Build the libFuzzer target of the FRI decoder (needs CMAKE_CXX_COMPILER=clang++)" OFF)
set(KITT_FRI_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
set(KITT_FRI_FUZZ_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fri_decode_fuzz.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/protocol.cpp)
set(KITT_FRI_FUZZ_BINARY "" CACHE INTERNAL "libFuzzer binary of the FRI decoder")
if(KITT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "KITT_FUZZ=ON needs clang: configure with -DCMAKE_CXX_COMPILER=clang++ "
      "(got ${CMAKE_CXX_COMPILER_ID})")
  endif()
  add_executable(fri_decode_fuzz ${KITT_FRI_FUZZ_SOURCES})
  target_include_directories(fri_decode_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(fri_decode_fuzz PRIVATE ${KITT_FRI_FUZZ_FLAGS})
  target_link_options(fri_decode_fuzz PRIVATE ${KITT_FRI_FUZZ_FLAGS})
  set_target_properties(fri_decode_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(KITT_FRI_FUZZ_BINARY ${CMAKE_BINARY_DIR}/tests/fri_decode_fuzz CACHE INTERNAL "")
elseif(KITT_FRI_FUZZ_TEST)
  find_program(KITT_CLANGXX NAMES clang++ clang++-14)
  if(KITT_CLANGXX AND NOT DEFINED KITT_CLANG_HAS_LIBFUZZER)
    file(WRITE ${CMAKE_BINARY_DIR}/fri_fuzz_probe.cpp
      "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
    execute_process(COMMAND ${KITT_CLANGXX} -fsanitize=fuzzer ${CMAKE_BINARY_DIR}/fri_fuzz_probe.cpp
      -o ${CMAKE_BINARY_DIR}/fri_fuzz_probe RESULT_VARIABLE probe OUTPUT_QUIET ERROR_QUIET)
    if(probe EQUAL 0)
      set(KITT_CLANG_HAS_LIBFUZZER ON CACHE INTERNAL "clang++ links -fsanitize=fuzzer")
    else()
      set(KITT_CLANG_HAS_LIBFUZZER OFF CACHE INTERNAL "clang++ links -fsanitize=fuzzer")
    endif()
  endif()
  if(KITT_CLANGXX AND KITT_CLANG_HAS_LIBFUZZER)
    set(KITT_FRI_FUZZ_BINARY ${CMAKE_BINARY_DIR}/tests/fri_decode_fuzz CACHE INTERNAL "")
    add_custom_command(OUTPUT ${KITT_FRI_FUZZ_BINARY}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/tests
      COMMAND ${KITT_CLANGXX} -std=c++20 ${KITT_FRI_FUZZ_FLAGS}
        -I${CMAKE_CURRENT_SOURCE_DIR}/include ${KITT_FRI_FUZZ_SOURCES} -o ${KITT_FRI_FUZZ_BINARY}
      DEPENDS ${KITT_FRI_FUZZ_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/include/kitt/fri/protocol.hpp
      COMMENT "Building the libFuzzer target fri_decode_fuzz with ${KITT_CLANGXX}")
    add_custom_target(fri_decode_fuzz ALL DEPENDS ${KITT_FRI_FUZZ_BINARY})
  else()
    message(STATUS "kitt-fri: no clang++ with libFuzzer; fri_decode_fuzz not built "
      "(install clang and libclang-rt-14-dev); the seeded corpus test still runs")
  endif()
endif()
