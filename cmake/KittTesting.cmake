# kitt_add_test(NAME <name> LABEL unit|replay|integration SOURCES <files> [LIBS <targets>]
#               [TIMEOUT <s>] [ARGS <args>] [STAGES asan|tsan ...])
# One executable per test source (CTest-level granularity and parallel runs), linked with the
# test support library and GoogleTest's main. Test binaries land in build/tests/.
# The sanitizer stages of `./kitt test` (docs/testing.md) select their tests by label: every unit
# and replay test gets the label `asan` here; STAGES adds `asan` and/or `tsan` to a test of any
# layer (kitt_stage_test below).
# KITT_TEST_DRIVER_FLAGS: compile options of the test drivers only (each test's own sources, not
# the libraries and processes they test, which keep the preset's flags). The ci preset compiles
# the drivers at -O1: a third less compile time for code whose speed no result depends on
# (docs/testing.md).
set(KITT_TEST_DRIVER_FLAGS "" CACHE STRING "Compile options of the test drivers (a ;-list)")
# KITT_PCH: the test drivers share one precompiled header of GoogleTest and Eigen (kitt_test_pch,
# built once per tree with the drivers' flags). Measured per driver (g++ 12, -O1 -g1): 1.5 s of
# 3.6-5.9 s saved for a light test, nothing for one whose time is template code generation; the
# header takes 8.8 s once. The CI presets turn it on (docs/testing.md); off elsewhere, where
# ccache does better. The header and every driver are compiled with -pthread (some drivers get
# it from their libraries; GCC refuses a PCH when _REENTRANT differs), and -Winvalid-pch makes a refused
# PCH a warning, an error under -Werror, so a silently unused PCH cannot creep in.
option(KITT_PCH "Precompiled GoogleTest + Eigen header for the test drivers" OFF)
if(KITT_BUILD_TESTS AND KITT_PCH)
  add_library(kitt_test_pch OBJECT ${CMAKE_CURRENT_LIST_DIR}/test_pch.cpp)
  target_link_libraries(kitt_test_pch PRIVATE kitt::options GTest::gtest Eigen3::Eigen)
  target_compile_options(kitt_test_pch PRIVATE ${KITT_TEST_DRIVER_FLAGS} -pthread)
  target_precompile_headers(kitt_test_pch PRIVATE <gtest/gtest.h> <Eigen/Dense>)
endif()

function(kitt_add_test)
  cmake_parse_arguments(ARG "" "NAME;LABEL;TIMEOUT" "SOURCES;LIBS;ARGS;STAGES" ${ARGN})
  if(NOT ARG_LABEL MATCHES "^(unit|replay|integration)$")
    message(FATAL_ERROR "kitt_add_test(${ARG_NAME}): LABEL must be unit, replay or integration, got '${ARG_LABEL}'")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE kitt::test_support ${ARG_LIBS} kitt::options
    GTest::gtest GTest::gtest_main)
  target_compile_options(${ARG_NAME} PRIVATE ${KITT_TEST_DRIVER_FLAGS})
  if(KITT_PCH)
    target_precompile_headers(${ARG_NAME} REUSE_FROM kitt_test_pch)
    target_compile_options(${ARG_NAME} PRIVATE -pthread $<$<CXX_COMPILER_ID:GNU>:-Winvalid-pch>)
  endif()
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${ARG_NAME} COMMAND ${ARG_NAME} ${ARG_ARGS})
  set_tests_properties(${ARG_NAME} PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "KITT_SOURCE_DIR=${CMAKE_SOURCE_DIR};KITT_BINARY_DIR=${CMAKE_BINARY_DIR};LCM_DEFAULT_URL=memq://")
  set(stages ${ARG_STAGES})
  if(ARG_LABEL MATCHES "^(unit|replay)$")
    list(APPEND stages asan)
  endif()
  kitt_stage_test(NAME ${ARG_NAME} TARGET ${ARG_NAME} STAGES ${stages})
endfunction()

# kitt_stage_test(NAME <test> [TARGET <build target>] STAGES asan|tsan ...)
# Puts a test into sanitizer stages: adds each stage as a label of the test (ctest -L asan) and
# its build target to the stage's build target stage_<stage> (kitt_add_stage_targets).
function(kitt_stage_test)
  cmake_parse_arguments(ARG "" "NAME;TARGET" "STAGES" ${ARGN})
  list(REMOVE_DUPLICATES ARG_STAGES)
  foreach(stage IN LISTS ARG_STAGES)
    if(NOT stage MATCHES "^(asan|tsan)$")
      message(FATAL_ERROR "kitt_stage_test(${ARG_NAME}): STAGES must be asan or tsan, got '${stage}'")
    endif()
    set_property(TEST ${ARG_NAME} APPEND PROPERTY LABELS ${stage})
    if(ARG_TARGET)
      set_property(GLOBAL APPEND PROPERTY KITT_STAGE_TARGETS_${stage} ${ARG_TARGET})
    endif()
  endforeach()
endfunction()

# kitt_add_stage_targets(): stage_asan and stage_tsan build exactly what the tests labelled
# asan / tsan run (their executables and, through their dependencies, the processes they start;
# stage_asan also the libFuzzer targets). Called once, after every test is added.
function(kitt_add_stage_targets)
  foreach(stage IN ITEMS asan tsan)
    add_custom_target(stage_${stage})
    get_property(targets GLOBAL PROPERTY KITT_STAGE_TARGETS_${stage})
    if(targets)
      add_dependencies(stage_${stage} ${targets})
    endif()
  endforeach()
  if(TARGET fuzz_targets)
    add_dependencies(stage_asan fuzz_targets)
  endif()
endfunction()

# kitt_add_bench(NAME <name> SOURCES <files> [LIBS <targets>]): a Google Benchmark executable in
# build/bench/, run by `./kitt bench`.
function(kitt_add_bench)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(NOT KITT_BUILD_BENCH)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} kitt::options benchmark::benchmark)
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

if(KITT_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(KITT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
