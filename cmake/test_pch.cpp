// The source of kitt_test_pch (cmake/KittTesting.cmake): the target exists to build the test
// drivers' precompiled header, which CMake compiles from the target's own flags.
