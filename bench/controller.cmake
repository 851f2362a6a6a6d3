# kitt-controller: one full controller step and its parts (TTC, per-stack IK, force estimate).
kitt_add_bench(NAME bench_controller SOURCES controller_bench.cpp LIBS kitt::controller)
if(TARGET bench_controller)
  target_compile_definitions(bench_controller PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_include_directories(bench_controller PRIVATE ${CMAKE_SOURCE_DIR}/tests/support/include)
endif()
