# kitt_learner: HMM primitives (fit, generation, refinement), files, store and LCM node.
add_library(kitt_learner STATIC
  src/hmm.cpp
  src/generation.cpp
  src/refinement.cpp
  src/demonstration.cpp
  src/model_file.cpp)
add_library(kitt::learner ALIAS kitt_learner)
target_include_directories(kitt_learner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_learner
  PUBLIC kitt::core Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json kitt::options)
