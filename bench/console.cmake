# kitt-console's CPU share while it streams a 1 kHz bus to two WebSocket clients
# (bench/console_bench.cpp); only where kitt-console is built.
if(TARGET kitt-console)
  kitt_add_bench(NAME bench_console SOURCES console_bench.cpp
    LIBS kitt::harness kitt::lcmtypes PkgConfig::LCM kitt_civetweb nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_console PRIVATE KITT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  add_dependencies(bench_console kitt-console)
endif()
