# kitt-soak: the real-time loop soak (`./kitt bench` runs it; README of bench/). Added by
# bench/CMakeLists.txt, so it is built with the benchmarks.
add_executable(kitt-soak main.cpp driver.cpp probe.cpp)
target_link_libraries(kitt-soak PRIVATE kitt::codec kitt::harness kitt::lcmtypes PkgConfig::LCM
  nlohmann_json::nlohmann_json CLI11::CLI11 kitt::options)
set_target_properties(kitt-soak PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# The processes it starts.
add_dependencies(kitt-soak kitt-sim kitt-controller kitt-learner kitt-logger)
