# Learner benchmark: batch fit (5 x 1000 x 3, L = 7, M = 1), one refinement, one generation.
kitt_add_bench(NAME bench_learner
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/learner_bench.cpp
          ${CMAKE_SOURCE_DIR}/tests/unit/learner/synthetic.cpp
  LIBS kitt::learner)
if(TARGET bench_learner)
  target_include_directories(bench_learner PRIVATE ${CMAKE_SOURCE_DIR}/tests/unit/learner)
endif()
