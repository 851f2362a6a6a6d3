# Seeded synthetic demonstrations shared by the learner's tests and benchmark.
add_library(kitt_learner_synthetic STATIC synthetic.cpp)
target_include_directories(kitt_learner_synthetic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_learner_synthetic PUBLIC kitt::learner_core PRIVATE kitt::options)

kitt_add_test(NAME learner_hmm_test LABEL unit SOURCES hmm_test.cpp
  LIBS kitt::learner_core kitt_learner_synthetic)
kitt_add_test(NAME learner_generation_test LABEL unit SOURCES generation_test.cpp
  LIBS kitt::learner_core kitt_learner_synthetic)
# (tsan: the node's worker thread)
kitt_add_test(NAME learner_node_test LABEL unit SOURCES node_test.cpp
  LIBS kitt::learner kitt_learner_synthetic STAGES tsan)
kitt_add_test(NAME learner_refinement_test LABEL unit SOURCES refinement_test.cpp
  LIBS kitt::learner_core kitt_learner_synthetic)
# Built against the core alone: fails to compile if an LCM header is reachable from it.
kitt_add_test(NAME learner_core_no_lcm_test LABEL unit SOURCES core_no_lcm_test.cpp
  LIBS kitt::learner_core)
