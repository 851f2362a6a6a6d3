kitt_add_test(NAME fri_protocol_test LABEL unit SOURCES protocol_test.cpp LIBS kitt::fri_protocol)
kitt_add_test(NAME fri_driver_test LABEL unit SOURCES driver_test.cpp LIBS kitt::fri_driver)
