# kitt_controller_core: Task Transition Control, per-stack IK, force estimation, primitive
# execution and recording, as plain structs and step functions. Eigen and kitt::core only: no
# LCM, no message types, no YAML (checked below and by controller_core_no_lcm_test).
add_library(kitt_controller_core STATIC
  src/prioritized_ik.cpp
  src/ttc.cpp
  src/force_estimation.cpp
  src/params.cpp
  src/reference.cpp
  src/tasks.cpp
  src/controller.cpp
  src/commands.cpp)
add_library(kitt::controller_core ALIAS kitt_controller_core)
target_include_directories(kitt_controller_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_controller_core PUBLIC kitt::core PRIVATE kitt::options)
# The step's small fixed-size kernels (IK levels, force estimate, tasks) unroll and vectorise
# further under GCC's -O3 cost model than at RelWithDebInfo's -O2: about 8 % of the step
# (bench/README.md). No reassociation, so the commands stay bit for bit the same
# (controller_replay_test).
if(KITT_SANITIZE STREQUAL "" AND NOT KITT_FUZZ AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/prioritized_ik.cpp src/force_estimation.cpp src/tasks.cpp
    src/controller.cpp PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:RelWithDebInfo,Release>:-O3>")
endif()

# The core must not reach LCM, nor YAML (the parameter file is read by the node).
kitt_core_layer(kitt_controller_core NODE kitt_controller_node FORBID yaml-cpp)

# kitt_controller_node: the LCM edge (message codec, raw subscriptions, preallocated messages)
# and the YAML configuration.
add_library(kitt_controller_node STATIC
  src/controller_codec.cpp
  src/controller_node.cpp
  src/params_file.cpp)
add_library(kitt::controller_node ALIAS kitt_controller_node)
# kitt::controller: everything (tests and tools that drive the node).
add_library(kitt::controller ALIAS kitt_controller_node)
target_include_directories(kitt_controller_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_controller_node
  PUBLIC kitt::controller_core kitt::core kitt::codec kitt::lcmtypes PkgConfig::LCM
  PRIVATE yaml-cpp kitt::options)

add_executable(kitt-controller src/main.cpp)
kitt_setup_source(src/main.cpp)
target_link_libraries(kitt-controller PRIVATE kitt::bus kitt::controller_node kitt::config CLI11::CLI11
  kitt::options)

