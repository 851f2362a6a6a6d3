# Third-party dependencies, all from Debian bookworm packages (the ./kitt script installs them).
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# urdfdom ships a config without a version file: do not ask for a version.
find_package(urdfdom REQUIRED)
# LCM 1.3.1 and ODE 0.16 ship no CMake config; use pkg-config.
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm>=1.3)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode>=0.16)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_program(KITT_LCM_GEN lcm-gen REQUIRED)
find_package(Java COMPONENTS Development)
