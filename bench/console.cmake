# kitt-console's CPU share while it streams a 1 kHz bus to two WebSocket clients, and the
# controller's step time with and without it (bench/console_bench.cpp); only where kitt-console
# is built.
if(TARGET kitt-console)
  kitt_add_bench(NAME bench_console SOURCES console_bench.cpp
    LIBS kitt::harness kitt::lcmtypes PkgConfig::LCM kitt_civetweb nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_console PRIVATE KITT_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(bench_console kitt-console kitt-sim kitt-controller)
endif()
