# kitt-info: loads a robot description and prints its chain (joints, limits, masses, the tip at
# the home pose). Used by `./kitt demo` until the simulated teaching session exists.
add_executable(kitt-info info_main.cpp)
target_link_libraries(kitt-info PRIVATE kitt::core CLI11::CLI11 kitt::options)
