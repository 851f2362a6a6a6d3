# kitt-sim real-time factor (bench/sim_bench.cpp).
kitt_add_bench(NAME bench_sim SOURCES sim_bench.cpp LIBS kitt::sim kitt::controller)
target_compile_definitions(bench_sim PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# BM_SimProcessUnpaced runs the kitt-sim executable itself.
target_compile_definitions(bench_sim PRIVATE KITT_SIM_EXE="$<TARGET_FILE:kitt-sim>")
add_dependencies(bench_sim kitt-sim)
