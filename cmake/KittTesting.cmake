# kitt_add_test(NAME <name> LABEL unit|replay|integration SOURCES <files> [LIBS <targets>]
#               [TIMEOUT <s>] [ARGS <args>])
# One executable per test source (CTest-level granularity and parallel runs), linked with the
# test support library and GoogleTest's main. Test binaries land in build/tests/.
function(kitt_add_test)
  cmake_parse_arguments(ARG "" "NAME;LABEL;TIMEOUT" "SOURCES;LIBS;ARGS" ${ARGN})
  if(NOT ARG_LABEL MATCHES "^(unit|replay|integration)$")
    message(FATAL_ERROR "kitt_add_test(${ARG_NAME}): LABEL must be unit, replay or integration, got '${ARG_LABEL}'")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE kitt::test_support ${ARG_LIBS} kitt::options
    GTest::gtest GTest::gtest_main)
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${ARG_NAME} COMMAND ${ARG_NAME} ${ARG_ARGS})
  set_tests_properties(${ARG_NAME} PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "KITT_SOURCE_DIR=${CMAKE_SOURCE_DIR};KITT_BINARY_DIR=${CMAKE_BINARY_DIR};LCM_DEFAULT_URL=memq://")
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
