# Google Benchmark suites; `./kitt bench` runs every executable in build/bench/ and merges their
# JSON into build/bench/results.json.
kitt_add_bench(NAME bench_kinematics SOURCES kinematics_bench.cpp LIBS kitt::core)
foreach(area IN ITEMS sim controller learner fri session)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
  endif()
endforeach()
target_compile_definitions(bench_kinematics PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# Peer benchmark against Orocos KDL (liborocos-kdl-dev, bench only).
find_package(orocos_kdl QUIET)
if(orocos_kdl_FOUND)
  kitt_add_bench(NAME bench_kinematics_peer SOURCES kinematics_peer_bench.cpp LIBS kitt::core)
  target_include_directories(bench_kinematics_peer SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(bench_kinematics_peer PRIVATE ${orocos_kdl_LIBRARIES})
  target_compile_definitions(bench_kinematics_peer PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
else()
  message(STATUS "kitt: Orocos KDL not found; the kinematics peer benchmark is not built")
endif()
