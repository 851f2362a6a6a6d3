kitt_add_test(NAME sim_node_test LABEL integration SOURCES sim_node_test.cpp LIBS kitt::sim)
