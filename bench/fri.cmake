# kitt-fri: per-datagram latency of decode + step + answer + publish against the 1 ms FRI cycle.
kitt_add_bench(NAME bench_fri SOURCES fri_bench.cpp LIBS kitt::fri_driver)
if(TARGET bench_fri)
  target_compile_definitions(bench_fri PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
