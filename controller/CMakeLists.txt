# kitt_controller: Task Transition Control, per-stack IK, force estimation, primitive execution
# and recording, the LCM node. kitt-controller: the thin executable.
add_library(kitt_controller STATIC
  src/prioritized_ik.cpp
  src/ttc.cpp
  src/force_estimation.cpp
  src/params.cpp
  src/reference.cpp
  src/controller.cpp)
add_library(kitt::controller ALIAS kitt_controller)
target_include_directories(kitt_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_controller
  PUBLIC kitt::core kitt::lcmtypes
  PRIVATE yaml-cpp
  PRIVATE kitt::options)
