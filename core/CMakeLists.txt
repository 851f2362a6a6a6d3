# kitt_core: the math (kinematics, and later dynamics, filters, TTC, HMM pieces shared by
# processes). No LCM, clocks, threads or sockets.
add_library(kitt_core STATIC
  src/check.cpp
  src/data_dir.cpp
  src/dynamics.cpp
  src/kinematics.cpp
  src/operator_params.cpp
  src/robot_state.cpp
  src/urdf_chain.cpp)
add_library(kitt::core ALIAS kitt_core)
target_include_directories(kitt_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_core
  PUBLIC Eigen3::Eigen
  PRIVATE urdfdom::urdfdom_model kitt::options)

add_subdirectory(codec)
add_subdirectory(bus)
add_subdirectory(config)
