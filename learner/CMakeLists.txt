# kitt_learner_core: HMM primitives (fit, generation, refinement), demonstrations, the model
# files and the store. Eigen, kitt::core and JSON: no LCM (kitt_core_layer, and
# learner_core_no_lcm_test).
add_library(kitt_learner_core STATIC
  src/hmm.cpp
  src/generation.cpp
  src/refinement.cpp
  src/demonstration.cpp
  src/model_file.cpp
  src/store.cpp)
add_library(kitt::learner_core ALIAS kitt_learner_core)
target_include_directories(kitt_learner_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_learner_core PUBLIC kitt::core Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json kitt::options)
kitt_core_layer(kitt_learner_core NODE kitt_learner_node)

# kitt_learner_node: the LCM edge (DEMONSTRATION, TEACH_COMMAND and PRIMITIVE_REQUEST in;
# PRIMITIVE, LEARNER_STATUS and TEACH_REPLY out) and its worker thread.
add_library(kitt_learner_node STATIC src/learner_node.cpp)
add_library(kitt::learner_node ALIAS kitt_learner_node)
# kitt::learner: everything (tests and tools that drive the node).
add_library(kitt::learner ALIAS kitt_learner_node)
target_link_libraries(kitt_learner_node
  PUBLIC kitt::learner_core kitt::core kitt::codec kitt::lcmtypes PkgConfig::LCM Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json kitt::options)

add_executable(kitt-learn src/learn_main.cpp)
kitt_setup_source(src/learn_main.cpp)
target_link_libraries(kitt-learn PRIVATE kitt::learner_core CLI11::CLI11 kitt::options)

add_executable(kitt-learner src/learner_main.cpp)
kitt_setup_source(src/learner_main.cpp)
target_link_libraries(kitt-learner PRIVATE kitt::bus kitt::learner CLI11::CLI11 PkgConfig::LCM kitt::options)

# The E-step's loops over whole sequences (emissions, sufficient statistics) are vectorised only
# under GCC's -O3 cost model; RelWithDebInfo compiles with -O2 (bench/README.md, Baum-Welch).
if(KITT_SANITIZE STREQUAL "" AND NOT KITT_FUZZ AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/hmm.cpp PROPERTIES
    COMPILE_OPTIONS "$<$<CONFIG:RelWithDebInfo,Release>:-O3>")
endif()
