# kitt_controller: Task Transition Control, per-stack IK, force estimation, primitive execution
# and recording, and the LCM node. kitt-controller: the thin executable.
add_library(kitt_controller STATIC
  src/prioritized_ik.cpp
  src/ttc.cpp
  src/force_estimation.cpp
  src/params.cpp
  src/reference.cpp
  src/controller.cpp
  src/controller_node.cpp)
add_library(kitt::controller ALIAS kitt_controller)
target_include_directories(kitt_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_controller
  PUBLIC kitt::core kitt::codec kitt::lcmtypes PkgConfig::LCM
  PRIVATE yaml-cpp kitt::options)

add_executable(kitt-controller src/main.cpp)
target_link_libraries(kitt-controller PRIVATE kitt::controller CLI11::CLI11 yaml-cpp kitt::options)
target_compile_definitions(kitt-controller PRIVATE KITT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
