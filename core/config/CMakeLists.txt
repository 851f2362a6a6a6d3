# kitt_config: the robot configuration file (robots/*.yaml), one loader for every process
# (yaml-cpp stays out of kitt_core).
add_library(kitt_config STATIC src/robot_config.cpp)
add_library(kitt::config ALIAS kitt_config)
target_include_directories(kitt_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_config PUBLIC kitt::core PRIVATE yaml-cpp kitt::options)
