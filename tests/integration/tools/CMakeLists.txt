# lcm-spy loads the project's jar and finds every message type (headless: it then stops at the
# missing display, which the script tolerates).
add_test(NAME tools_spy_loads_types
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/spy_loads_types.sh ${CMAKE_SOURCE_DIR}/tools/spy.sh
          ${CMAKE_BINARY_DIR}/kitt_types.jar ${CMAKE_SOURCE_DIR}/lcmtypes)
set_tests_properties(tools_spy_loads_types PROPERTIES LABELS integration TIMEOUT 60)

add_test(NAME tools_kitt_info_lwr
  COMMAND ${CMAKE_BINARY_DIR}/bin/kitt-info --urdf ${CMAKE_SOURCE_DIR}/robots/lwr4plus.urdf)
set_tests_properties(tools_kitt_info_lwr PROPERTIES LABELS integration TIMEOUT 30
  PASS_REGULAR_EXPRESSION "joints: 7.*tip position at home.*1.1785")
add_test(NAME tools_kitt_info_bad_urdf
  COMMAND ${CMAKE_BINARY_DIR}/bin/kitt-info --urdf /nonexistent.urdf)
set_tests_properties(tools_kitt_info_bad_urdf PROPERTIES LABELS integration TIMEOUT 30
  WILL_FAIL TRUE)

# cmake --install: a relocatable layout that finds its data beside the executables and carries
# no path of the source or build tree (kitt/core/data_dir.hpp).
add_test(NAME tools_install_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(tools_install_test PROPERTIES LABELS integration TIMEOUT 120)

# kitt-log2model on the curated session logs: the store's models are the session's, --check.
kitt_add_test(NAME tools_log2model_test LABEL integration SOURCES log2model_test.cpp
  LIBS kitt::log_replay TIMEOUT 300)
add_dependencies(tools_log2model_test kitt-log2model)

# docs/replay.md: lcm-logplayer of a session log into a running kitt-learner publishes PRIMITIVE
# (udpm inside a private network namespace; needs root, as in CI).
add_test(NAME tools_logplayer_learner
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/logplayer_learner.sh ${CMAKE_BINARY_DIR}/bin
          ${CMAKE_SOURCE_DIR}/tests/data/replay/batch.lcmlog)
set_tests_properties(tools_logplayer_learner PROPERTIES LABELS integration TIMEOUT 120)

# kitt-console as a process (udpm in a private network namespace; root, as in CI): /api/state,
# the WebSocket stream, bad input, command-line errors. Only where kitt-console is built.
if(TARGET kitt-console)
  kitt_add_test(NAME tools_console_test LABEL integration SOURCES console_test.cpp
    LIBS kitt::harness kitt_civetweb TIMEOUT 120)
  add_dependencies(tools_console_test kitt-console)
  # The console's batched udpm reader: the assembler on hand-made datagrams, the socket against
  # LCM's own publisher (a private network namespace; root).
  kitt_add_test(NAME tools_console_udpm_test LABEL integration SOURCES console_udpm_test.cpp
    LIBS kitt::console_node kitt::harness TIMEOUT 60)
endif()

# kitt-console's page in Debian's headless chromium, driven by puppeteer-core (from the page's
# package-lock.json, in the build tree). `./kitt test` installs chromium.
if(TARGET kitt-console)
  find_program(KITT_CHROMIUM chromium)
  find_program(KITT_NODE node)
  if(KITT_CHROMIUM AND KITT_NODE)
    # The follow lag (TheModelFollows...) is a timing test: tools_console_follow_test runs it
    # alone (RUN_SERIAL), not beside a lockstep session that takes both cores.
    kitt_add_test(NAME tools_console_browser_test LABEL integration
      SOURCES console_browser_test.cpp LIBS kitt::harness kitt::codec kitt_civetweb TIMEOUT 600
      ARGS --gtest_filter=-ConsoleBrowser.TheModelFollows*)
    add_dependencies(tools_console_browser_test kitt-console)
    add_test(NAME tools_console_follow_test
      COMMAND tools_console_browser_test --gtest_filter=ConsoleBrowser.TheModelFollows*)
    set_tests_properties(tools_console_follow_test PROPERTIES LABELS integration TIMEOUT 180
      RUN_SERIAL TRUE
      ENVIRONMENT "KITT_SOURCE_DIR=${CMAKE_SOURCE_DIR};KITT_BINARY_DIR=${CMAKE_BINARY_DIR};LCM_DEFAULT_URL=memq://")
    # The page against the real kitt-sim (--rate 1) and kitt-controller: the f_e arrow of a
    # SIM_PUSH, STOP from the page taken by the controller (the kitt-teach process tests' set-up).
    kitt_add_test(NAME tools_console_live_test LABEL integration
      SOURCES console_live_test.cpp LIBS kitt::harness kitt_civetweb TIMEOUT 600)
    add_dependencies(tools_console_live_test kitt-console kitt-sim kitt-controller)
    foreach(t IN ITEMS tools_console_browser_test tools_console_follow_test tools_console_live_test)
      set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT
        "KITT_NODE=${KITT_NODE}"
        "KITT_CHROMIUM=${KITT_CHROMIUM}"
        "KITT_CONSOLE_BROWSER_CHECK=${CMAKE_CURRENT_SOURCE_DIR}/console_browser_check.cjs"
        "KITT_CONSOLE_BROWSER_PANEL=${CMAKE_CURRENT_SOURCE_DIR}/console_browser_panel.cjs"
        "NODE_PATH=${CMAKE_BINARY_DIR}/tools/console/web/node_modules")
    endforeach()
  else()
    message(STATUS "kitt: tools_console_browser_test is not added: no chromium or node (./kitt test installs chromium)")
  endif()
endif()

# The README's replay: lcm-logplayer of a session log into a running kitt-console (udpm in a
# private network namespace; root).
if(TARGET kitt-console)
  add_test(NAME tools_console_logplayer_test
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/console_logplayer.sh ${CMAKE_BINARY_DIR}/bin
            ${CMAKE_SOURCE_DIR}/tests/data/replay/controller.lcmlog ${CMAKE_BINARY_DIR}/lcmtypes/python)
  set_tests_properties(tools_console_logplayer_test PROPERTIES LABELS integration TIMEOUT 120)
endif()

# `kitt-session --console` (./kitt demo --console): a short session watched by the console.
if(TARGET kitt-console)
  kitt_add_test(NAME tools_console_session_test LABEL integration
    SOURCES console_session_test.cpp LIBS kitt::harness kitt_civetweb TIMEOUT 300)
  add_dependencies(tools_console_session_test kitt-console kitt-session kitt-sim
    kitt-controller kitt-learner kitt-logger)
endif()

# Without npm kitt-console is skipped with one configure message and the rest builds
# (a fresh configure in a temporary tree, ninja's dry run).
add_test(NAME tools_console_skipped_without_npm
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/console_skipped.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(tools_console_skipped_without_npm PROPERTIES LABELS integration TIMEOUT 120)
