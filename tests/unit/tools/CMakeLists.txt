kitt_add_test(NAME tools_session_test LABEL unit SOURCES session_test.cpp LIBS kitt::session)
