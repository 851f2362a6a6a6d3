# Google Benchmark suites; `./kitt bench` runs every executable in build/bench/ and merges their
# JSON into build/bench/results.json.
kitt_add_bench(NAME bench_kinematics SOURCES kinematics_bench.cpp LIBS kitt::core)
foreach(area IN ITEMS sim controller learner fri session)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
  endif()
endforeach()
target_compile_definitions(bench_kinematics PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
