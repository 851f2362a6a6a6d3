# kitt-console (tools/console/README.md): the bridge from the bus to the browser and its page.
#
# kitt_console_core: the logic without I/O (inbox, model, JSON, decimation, the operator panel's
# commands with kitt-teach's parser and outcomes); always built, with
# its unit tests. kitt-console itself needs CivetWeb (Debian libcivetweb-dev) and npm at
# configure time (the page is bundled at build time from the npm packages pinned by
# web/package-lock.json); without either it is skipped with one configure message, and nothing
# else depends on it.
add_library(kitt_console_core STATIC console_core.cpp operator_desk.cpp)
add_library(kitt::console_core ALIAS kitt_console_core)
target_include_directories(kitt_console_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kitt_console_core PUBLIC kitt::lcmtypes kitt::teach_core
  nlohmann_json::nlohmann_json PRIVATE kitt::codec kitt::core kitt::options)

# Debian's civetweb-config.cmake cannot be used: it also imports the civetweb executable of
# another package (/usr/bin/civetweb) and fails when that is not installed. The header and the
# library are enough.
find_path(KITT_CIVETWEB_INCLUDE_DIR civetweb.h)
find_library(KITT_CIVETWEB_LIBRARY civetweb)
set(civetweb_FOUND OFF)
if(KITT_CIVETWEB_INCLUDE_DIR AND KITT_CIVETWEB_LIBRARY)
  set(civetweb_FOUND ON)
  add_library(kitt_civetweb INTERFACE)
  target_include_directories(kitt_civetweb SYSTEM INTERFACE ${KITT_CIVETWEB_INCLUDE_DIR})
  target_link_libraries(kitt_civetweb INTERFACE ${KITT_CIVETWEB_LIBRARY} ${CMAKE_DL_LIBS})
endif()
# KITT_NPM: the npm to use (a path that does not exist counts as none).
find_program(KITT_NPM npm)
if(KITT_NPM AND NOT EXISTS "${KITT_NPM}")
  set(KITT_NPM_USABLE OFF)
else()
  set(KITT_NPM_USABLE ${KITT_NPM})
endif()
if(NOT civetweb_FOUND OR NOT KITT_NPM_USABLE)
  set(missing "")
  if(NOT civetweb_FOUND)
    list(APPEND missing "CivetWeb (libcivetweb-dev)")
  endif()
  if(NOT KITT_NPM_USABLE)
    list(APPEND missing "npm")
  endif()
  list(JOIN missing " and " missing)
  message(STATUS "kitt: kitt-console is skipped: ${missing} not found (./kitt deps installs them); everything else builds")
  return()
endif()

# The page: npm ci (node_modules in the build tree, the versions of package-lock.json), then
# esbuild bundles src/ into web/dist/. Nothing is fetched when the console runs.
set(web_src ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_build ${CMAKE_CURRENT_BINARY_DIR}/web)
set(KITT_CONSOLE_WEB_DIR ${web_build}/dist)
set(web_sources ${web_src}/src/main.js ${web_src}/src/scene.js ${web_src}/src/plots.js
  ${web_src}/src/panels.js ${web_src}/src/operator.js)
set(web_static ${web_src}/src/index.html ${web_src}/src/style.css ${web_src}/src/favicon.svg)
add_custom_command(
  OUTPUT ${web_build}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${web_build}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_src}/package.json ${web_src}/package-lock.json ${web_build}
  COMMAND ${KITT_NPM} ci --no-audit --no-fund --loglevel=error
  DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
  WORKING_DIRECTORY ${web_build}
  COMMENT "npm ci: kitt-console's npm packages (package-lock.json) into the build tree"
  VERBATIM)
add_custom_command(
  OUTPUT ${KITT_CONSOLE_WEB_DIR}/console.js ${KITT_CONSOLE_WEB_DIR}/index.html
  COMMAND ${CMAKE_COMMAND} -E make_directory ${KITT_CONSOLE_WEB_DIR}
  COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${web_build}/node_modules
          ${web_build}/node_modules/.bin/esbuild ${web_src}/src/main.js --bundle --format=esm
          --minify --sourcemap --target=es2020 --log-level=warning
          --outfile=${KITT_CONSOLE_WEB_DIR}/console.js
  COMMAND ${CMAKE_COMMAND} -E copy ${web_static} ${KITT_CONSOLE_WEB_DIR}
  DEPENDS ${web_build}/node_modules/.package-lock.json ${web_sources} ${web_static}
  COMMENT "esbuild: kitt-console's page into ${KITT_CONSOLE_WEB_DIR}"
  VERBATIM)
add_custom_target(kitt_console_web ALL
  DEPENDS ${KITT_CONSOLE_WEB_DIR}/console.js ${KITT_CONSOLE_WEB_DIR}/index.html)

add_library(kitt_console_node STATIC console_node.cpp udpm_reader.cpp)
add_library(kitt::console_node ALIAS kitt_console_node)
target_link_libraries(kitt_console_node PUBLIC kitt::bus kitt::console_core PkgConfig::LCM
  kitt_civetweb Threads::Threads PRIVATE kitt::core kitt::teach kitt::options)

add_executable(kitt-console main.cpp)
kitt_setup_source(main.cpp)
target_link_libraries(kitt-console PRIVATE kitt::console_node kitt::config CLI11::CLI11
  kitt::options)
add_dependencies(kitt-console kitt_console_web)
# The page in the data directory (kitt/core/data_dir.hpp): linked into the build tree's, copied
# into an installed one.
file(CREATE_LINK ${KITT_CONSOLE_WEB_DIR} ${KITT_BUILD_DATA_DIR}/console SYMBOLIC)
install(DIRECTORY ${KITT_CONSOLE_WEB_DIR}/ DESTINATION ${KITT_INSTALL_DATA_DIR}/console)
install(TARGETS kitt-console RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# kitt-console-shots: screenshots of the page's views in headless chromium (shots.cjs, with the
# build tree's puppeteer-core), for kitt-session --console-shots (./kitt demo's report).
set(KITT_CONSOLE_NODE_MODULES ${web_build}/node_modules)
set(KITT_CONSOLE_SHOTS_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/shots.cjs)
configure_file(kitt-console-shots.in ${CMAKE_BINARY_DIR}/bin/kitt-console-shots @ONLY
  FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
