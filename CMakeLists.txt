cmake_minimum_required(VERSION 3.25)
project(kitt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_BINARY_DIR)
  message(FATAL_ERROR "kitt: in-source builds are not supported; use a preset (cmake --preset release)")
endif()

option(KITT_BUILD_TESTS "Build the test suite" ON)
option(KITT_BUILD_BENCH "Build the Google Benchmark suites" ON)
option(KITT_WERROR "Treat warnings as errors" OFF)
set(KITT_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address', 'thread'")
option(KITT_FUZZ "Build the libFuzzer targets (fuzz/, drivers/fri/fuzz/); needs CMAKE_CXX_COMPILER=clang++" OFF)
# Without KITT_FUZZ: build the FRI decoder's libFuzzer target on the side with clang and run it
# for 10 s as the unit test fri_decode_fuzz. The ci preset turns it off: CI's asan stage runs the
# same target with the same seed (fuzz_fri_decode), with the other libFuzzer targets.
option(KITT_FRI_FUZZ_TEST "Build fri_decode_fuzz with clang in a non-fuzz tree and run it as a unit test" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)

# The data directory (kitt/core/data_dir.hpp): the executables find robots/, scenarios/ and the
# console's page in ../share/kitt beside their own directory. In the build tree it holds links
# to the source tree (and to the console's bundle, tools/console); `cmake --install` copies them
# to PREFIX/share/kitt. No executable carries a path of the source tree.
set(KITT_BUILD_DATA_DIR ${CMAKE_BINARY_DIR}/share/kitt)
set(KITT_INSTALL_DATA_DIR ${CMAKE_INSTALL_DATADIR}/kitt)
file(MAKE_DIRECTORY ${KITT_BUILD_DATA_DIR})
foreach(dir IN ITEMS robots scenarios lcmtypes)
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${dir} ${KITT_BUILD_DATA_DIR}/${dir} SYMBOLIC)
endforeach()
include(KittWarnings)
include(KittDependencies)
include(KittLcmTypes)
include(KittTesting)
include(KittLayers)

add_subdirectory(lcmtypes)
add_subdirectory(core)

# Process folders; each owns its CMakeLists.txt.
foreach(dir IN ITEMS sim controller learner drivers/fri tools)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(KITT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(KITT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(KITT_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
# The install layout: PREFIX/bin/kitt-* and PREFIX/share/kitt/ (robots, scenarios, the message
# definitions and, when built, the console's page and lcm-spy's jar).
install(TARGETS kitt-sim kitt-controller kitt-learner kitt-learn kitt-fri kitt-krc-emulator
  kitt-session kitt-logger kitt-teach kitt-info kitt-log2model kitt-netns
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY robots scenarios DESTINATION ${KITT_INSTALL_DATA_DIR})
install(DIRECTORY lcmtypes/ DESTINATION ${KITT_INSTALL_DATA_DIR}/lcmtypes
  FILES_MATCHING PATTERN "*.lcm")
if(TARGET kitt_lcmtypes_jar)
  install(FILES ${CMAKE_BINARY_DIR}/kitt_types.jar DESTINATION ${KITT_INSTALL_DATA_DIR})
endif()

# The build targets of the sanitizer stages (stage_asan, stage_tsan), once every test exists.
kitt_add_stage_targets()
