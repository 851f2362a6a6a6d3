# kitt_learner: HMM primitives (fit, generation, refinement), files, store and LCM node.
add_library(kitt_learner STATIC
  src/hmm.cpp
  src/generation.cpp
  src/refinement.cpp
  src/demonstration.cpp
  src/model_file.cpp
  src/store.cpp
  src/learner_node.cpp)
add_library(kitt::learner ALIAS kitt_learner)
target_include_directories(kitt_learner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_learner
  PUBLIC kitt::core kitt::codec kitt::lcmtypes Eigen3::Eigen PkgConfig::LCM Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json kitt::options)

add_executable(kitt-learn src/learn_main.cpp)
kitt_setup_source(src/learn_main.cpp)
target_link_libraries(kitt-learn PRIVATE kitt::learner CLI11::CLI11 kitt::options)

add_executable(kitt-learner src/learner_main.cpp)
kitt_setup_source(src/learner_main.cpp)
target_link_libraries(kitt-learner PRIVATE kitt::bus kitt::learner CLI11::CLI11 PkgConfig::LCM kitt::options)

# The E-step's loops over whole sequences (emissions, sufficient statistics) are vectorised only
# under GCC's -O3 cost model; RelWithDebInfo compiles with -O2 (bench/README.md, Baum-Welch).
if(KITT_SANITIZE STREQUAL "" AND NOT KITT_FUZZ AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/hmm.cpp PROPERTIES
    COMPILE_OPTIONS "$<$<CONFIG:RelWithDebInfo,Release>:-O3>")
endif()
