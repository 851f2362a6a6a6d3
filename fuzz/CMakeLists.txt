# libFuzzer targets of kitt's readers and decoders (fuzz/README.md). Built only in a clang tree
# with KITT_FUZZ=ON (preset `asan`), where kitt::sanitizers compiles every kitt target with
# -fsanitize=fuzzer-no-link,address,undefined; the targets here add libFuzzer's main.
#   cmake --build --preset fuzz     # every target + the generated seeds (fuzz_targets)
#   ctest --preset fuzz             # each for KITT_FUZZ_SECONDS (label fuzz; also labelled asan)
if(NOT KITT_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/: KITT_FUZZ=ON needs CMAKE_CXX_COMPILER=clang++ (got ${CMAKE_CXX_COMPILER_ID})")
endif()

set(KITT_FUZZ_SECONDS 10 CACHE STRING "Seconds each fuzz target runs under ctest -L fuzz")

# Generated seeds (valid messages, model files, the test CSVs and the scenario files), next to the
# committed ones in fuzz/seeds/.
set(KITT_FUZZ_SEED_DIR ${CMAKE_CURRENT_BINARY_DIR}/seeds)
add_executable(fuzz_seed_gen seed_gen.cpp)
target_link_libraries(fuzz_seed_gen PRIVATE kitt::learner kitt::core kitt::lcmtypes kitt::options)
add_custom_command(OUTPUT ${KITT_FUZZ_SEED_DIR}/stamp
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${KITT_FUZZ_SEED_DIR}
  COMMAND fuzz_seed_gen ${PROJECT_SOURCE_DIR} ${KITT_FUZZ_SEED_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${KITT_FUZZ_SEED_DIR}/stamp
  DEPENDS fuzz_seed_gen ${PROJECT_SOURCE_DIR}/robots/lwr4plus.urdf
  COMMENT "Generating the fuzz seed corpora"
  VERBATIM)
add_custom_target(fuzz_seeds DEPENDS ${KITT_FUZZ_SEED_DIR}/stamp)
add_custom_target(fuzz_targets)
add_dependencies(fuzz_targets fuzz_seeds)

# kitt_fuzz_test(NAME <test> COMMAND <binary> [CORPUS <seed folder name>]): run for
# KITT_FUZZ_SECONDS with a fixed seed, a fresh working corpus in the build tree, the committed and
# generated seeds read-only, and crash artifacts in <tree>/fuzz/artifacts/.
function(kitt_fuzz_test)
  cmake_parse_arguments(ARG "" "NAME;COMMAND;CORPUS" "" ${ARGN})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus/${ARG_NAME})
  set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
  file(MAKE_DIRECTORY ${work} ${artifacts})
  set(dirs ${work})
  if(ARG_CORPUS)
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${ARG_CORPUS})
      list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${ARG_CORPUS})
    endif()
    list(APPEND dirs ${KITT_FUZZ_SEED_DIR}/${ARG_CORPUS})
  endif()
  add_test(NAME ${ARG_NAME}
    COMMAND ${ARG_COMMAND} -seed=1 -max_total_time=${KITT_FUZZ_SECONDS} -timeout=10
      -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=${artifacts}/${ARG_NAME}- ${dirs})
  math(EXPR timeout "${KITT_FUZZ_SECONDS} + 60")
  set_tests_properties(${ARG_NAME} PROPERTIES LABELS fuzz TIMEOUT ${timeout}
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1")
  # Part of the asan stage (its targets are built by stage_asan through fuzz_targets).
  kitt_stage_test(NAME ${ARG_NAME} STAGES asan)
endfunction()

# kitt_add_fuzz(NAME <target> SOURCES <files> LIBS <targets> CORPUS <seed folder name>)
function(kitt_add_fuzz)
  cmake_parse_arguments(ARG "" "NAME;CORPUS" "SOURCES;LIBS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} kitt::options)
  target_link_options(${ARG_NAME} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${ARG_NAME} PRIVATE KITT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(fuzz_targets ${ARG_NAME})
  string(REGEX REPLACE "_fuzz$" "" short ${ARG_NAME})
  kitt_fuzz_test(NAME fuzz_${short} COMMAND ${ARG_NAME} CORPUS ${ARG_CORPUS})
endfunction()

kitt_add_fuzz(NAME lcm_messages_fuzz CORPUS lcm_messages
  SOURCES lcm_messages_fuzz.cpp lcm_schema.cpp
  LIBS kitt::codec kitt::controller kitt::learner kitt::sim nlohmann_json::nlohmann_json)
kitt_add_fuzz(NAME learner_csv_fuzz CORPUS learner_csv
  SOURCES learner_csv_fuzz.cpp LIBS kitt::learner)
kitt_add_fuzz(NAME learner_model_fuzz CORPUS learner_model
  SOURCES learner_model_fuzz.cpp LIBS kitt::learner nlohmann_json::nlohmann_json)
kitt_add_fuzz(NAME sim_scenario_fuzz CORPUS sim_scenario
  SOURCES sim_scenario_fuzz.cpp LIBS kitt::sim)

# The FRI datagram decoders (drivers/fri/fuzz/, built there; no seeds: it overlays valid
# datagrams itself).
if(TARGET fri_decode_fuzz)
  add_dependencies(fuzz_targets fri_decode_fuzz)
  kitt_fuzz_test(NAME fuzz_fri_decode COMMAND ${KITT_FRI_FUZZ_BINARY})
endif()
