# (tsan: the session tool's process group, child processes and signals)
kitt_add_test(NAME tools_session_test LABEL unit SOURCES session_test.cpp LIBS kitt::session
  STAGES tsan)

# The bus relay's recording (tsan: the relay is a thread beside its callers).
kitt_add_test(NAME tools_bus_relay_test LABEL unit SOURCES bus_relay_test.cpp LIBS kitt::harness kitt::bus
  STAGES tsan)

# kitt-report on synthetic logs written with the generated Python classes (claims, figures, CSV,
# damaged and empty logs). /usr/bin/python3: Debian's, with matplotlib and numpy.
add_test(NAME tools_report_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_test.py)
set_tests_properties(tools_report_test PROPERTIES LABELS unit TIMEOUT 180
  ENVIRONMENT "KITT_PYTHON_TYPES=${CMAKE_BINARY_DIR}/lcmtypes/python;KITT_REPORT_DIR=${CMAKE_SOURCE_DIR}/tools/report;MPLBACKEND=Agg")

# The generated scenario files match their generator (tools/scenarios/make_scenarios.py).
add_test(NAME scenarios_generated_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scenarios_generated_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(scenarios_generated_test PROPERTIES LABELS unit TIMEOUT 60)

# kitt-teach: its core (words, replies, exit codes, status text, scripts) and its node on memq://.
kitt_add_test(NAME tools_teach_test LABEL unit SOURCES teach_test.cpp teach_script_test.cpp
  LIBS kitt::teach)

# kitt-console's core: inbox, decimation, decoding, validation and JSON (no LCM, no sockets).
kitt_add_test(NAME tools_console_core_test LABEL unit SOURCES console_core_test.cpp
  LIBS kitt::console_core)
