# kitt across two machines, emulated by two network namespaces joined by a veth pair (root):
# kitt-sim and kitt-controller on one side, kitt-learner on the other, LCM udpm ttl=1.
# docs/multihost.md describes the real set-up and how to run this test.
kitt_add_test(NAME multihost_refinement_test LABEL integration
  SOURCES refinement_test.cpp LIBS kitt::fault_support TIMEOUT 180)
add_dependencies(multihost_refinement_test kitt-sim kitt-controller kitt-learner)
