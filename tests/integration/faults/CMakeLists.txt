# Fault injection: the kitt processes killed, starved of disk, fed malformed LCM traffic and
# FRI link faults. The process tests run the real executables inside private network (and
# mount) namespaces on a lossless bus (kitt::harness::BusRelay): they need root, as in CI.
add_library(kitt_fault_support STATIC fault_support.cpp)
add_library(kitt::fault_support ALIAS kitt_fault_support)
target_include_directories(kitt_fault_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_fault_support PUBLIC kitt::harness kitt::core kitt::lcmtypes PkgConfig::LCM
  PRIVATE kitt::codec kitt::options)

kitt_add_test(NAME faults_controller_kill_test LABEL integration
  SOURCES controller_kill_test.cpp LIBS kitt::fault_support TIMEOUT 120)
add_dependencies(faults_controller_kill_test kitt-sim kitt-controller)
kitt_add_test(NAME faults_learner_kill_test LABEL integration
  SOURCES learner_kill_test.cpp LIBS kitt::fault_support kitt::learner TIMEOUT 120)
add_dependencies(faults_learner_kill_test kitt-learner)
kitt_add_test(NAME faults_learner_disk_test LABEL integration
  SOURCES learner_disk_test.cpp LIBS kitt::fault_support kitt::learner TIMEOUT 120)
add_dependencies(faults_learner_disk_test kitt-learner)
kitt_add_test(NAME faults_malformed_lcm_test LABEL integration
  SOURCES malformed_lcm_test.cpp LIBS kitt::fault_support TIMEOUT 180)
add_dependencies(faults_malformed_lcm_test kitt-sim kitt-controller kitt-learner)
# In-process: Simulator + FriPlant + KRC emulator over 127.0.0.1 to kitt-fri's node, the real
# controller on memq; bursts of FRI faults during an execution.
kitt_add_test(NAME faults_fri_burst_test LABEL integration SOURCES fri_burst_test.cpp
  LIBS kitt::fault_support kitt::controller kitt::sim kitt::harness_fri
  TIMEOUT 120)
# The FRI path as processes (kitt-sim --fri, kitt-fri, kitt-controller, kitt-teach) with a burst
# of datagram loss during HOME that drops the KRC to monitor mode.
kitt_add_test(NAME faults_fri_process_test LABEL integration SOURCES fri_process_test.cpp
  LIBS kitt::harness kitt::lcmtypes PkgConfig::LCM TIMEOUT 240)
add_dependencies(faults_fri_process_test kitt-sim kitt-fri kitt-controller kitt-teach)
