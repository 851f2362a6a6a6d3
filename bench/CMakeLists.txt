# Google Benchmark suites; `./kitt bench` runs every executable in build/bench/ and merges their
# JSON into build/bench/results.json.
kitt_add_bench(NAME bench_kinematics SOURCES kinematics_bench.cpp LIBS kitt::core)
foreach(area IN ITEMS sim controller learner fri session console)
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
  # Damped least-squares velocity IK: kitt-controller's StackSolver vs KDL's ChainIkSolverVel_wdls.
  kitt_add_bench(NAME bench_ik_peer SOURCES ik_peer_bench.cpp LIBS kitt::controller)
  target_include_directories(bench_ik_peer SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(bench_ik_peer PRIVATE ${orocos_kdl_LIBRARIES})
  target_compile_definitions(bench_ik_peer PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
else()
  message(STATUS "kitt: Orocos KDL not found; the kinematics peer benchmark is not built")
endif()

# Peer benchmark against GHMM (libghmm-dev, bench only; no CMake or pkg-config file ships).
find_path(GHMM_INCLUDE_DIR ghmm/sreestimate.h)
find_library(GHMM_LIBRARY ghmm)
if(GHMM_INCLUDE_DIR AND GHMM_LIBRARY AND TARGET kitt::learner)
  kitt_add_bench(NAME bench_hmm_peer
    SOURCES hmm_peer_bench.cpp ghmm_clapack_shim.cpp
            ${CMAKE_SOURCE_DIR}/tests/unit/learner/synthetic.cpp
    LIBS kitt::learner)
  target_include_directories(bench_hmm_peer PRIVATE ${CMAKE_SOURCE_DIR}/tests/unit/learner)
  target_include_directories(bench_hmm_peer SYSTEM PRIVATE ${GHMM_INCLUDE_DIR})
  # libghmm's missing clapack_* symbols come from ghmm_clapack_shim.cpp over Fortran LAPACK.
  find_library(KITT_LAPACK_LIBRARY NAMES liblapack.so.3 lapack)
  target_link_libraries(bench_hmm_peer PRIVATE ${GHMM_LIBRARY} ${KITT_LAPACK_LIBRARY})
else()
  message(STATUS "kitt: GHMM not found (libghmm-dev); the HMM peer benchmark is not built")
endif()

# The real-time loop soak (tools/soak/, executable kitt-soak in bin/).
if(TARGET kitt::harness)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tools/soak ${CMAKE_BINARY_DIR}/tools/soak)
endif()
