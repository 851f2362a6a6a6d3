add_library(kitt_test_support STATIC
  allocation_counter.cpp
  paths.cpp)
add_library(kitt::test_support ALIAS kitt_test_support)
target_include_directories(kitt_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_test_support PUBLIC kitt::core GTest::gtest PRIVATE kitt::options)
target_compile_definitions(kitt_test_support PRIVATE
  KITT_SOURCE_DIR_DEFAULT="${CMAKE_SOURCE_DIR}" KITT_BINARY_DIR_DEFAULT="${CMAKE_BINARY_DIR}")
