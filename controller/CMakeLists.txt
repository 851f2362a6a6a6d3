# kitt_controller_core: Task Transition Control, per-stack IK, force estimation, primitive
# execution and recording, as plain structs and step functions. Eigen and kitt::core only: no
# LCM, no message types, no YAML (checked below and by controller_core_no_lcm_test).
add_library(kitt_controller_core STATIC
  src/prioritized_ik.cpp
  src/ttc.cpp
  src/force_estimation.cpp
  src/params.cpp
  src/reference.cpp
  src/tasks.cpp
  src/controller.cpp
  src/commands.cpp)
add_library(kitt::controller_core ALIAS kitt_controller_core)
target_include_directories(kitt_controller_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_controller_core PUBLIC kitt::core PRIVATE kitt::options)
# The step's small fixed-size kernels (IK levels, force estimate, tasks) unroll and vectorise
# further under GCC's -O3 cost model than at RelWithDebInfo's -O2: about 8 % of the step
# (bench/README.md). No reassociation, so the commands stay bit for bit the same
# (controller_replay_test).
if(KITT_SANITIZE STREQUAL "" AND NOT KITT_FUZZ AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/prioritized_ik.cpp src/force_estimation.cpp src/tasks.cpp
    src/controller.cpp PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:RelWithDebInfo,Release>:-O3>")
endif()

# The core must not reach LCM: walk its link closure at configure time and fail on any LCM
# target (the runtime, the generated types, or the codec that brings them).
function(kitt_forbid_links target)
  set(queue ${target})
  set(seen "")
  while(queue)
    list(POP_FRONT queue item)
    if(item IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${item})
    if(TARGET ${item})
      get_target_property(aliased ${item} ALIASED_TARGET)
      if(aliased)
        list(APPEND queue ${aliased})
        continue()
      endif()
      get_target_property(links ${item} LINK_LIBRARIES)
      get_target_property(iface ${item} INTERFACE_LINK_LIBRARIES)
      foreach(l IN LISTS links iface)
        if(l AND NOT l MATCHES "NOTFOUND$")
          string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
          list(APPEND queue ${l})
        endif()
      endforeach()
    endif()
    if(item MATCHES "(^|::|_)(LCM|lcm|lcmtypes|kitt_lcmtypes|kitt_codec|codec|yaml-cpp)$")
      message(FATAL_ERROR "${target} links ${item}: the controller core must stay free of LCM "
        "(message conversions belong in kitt_controller_node)")
    endif()
  endwhile()
endfunction()
# Deferred to the end of the configure, so a link added anywhere later is seen as well.
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL kitt_forbid_links kitt_controller_core)

# kitt_controller_node: the LCM edge (message codec, raw subscriptions, preallocated messages)
# and the YAML configuration.
add_library(kitt_controller_node STATIC
  src/controller_codec.cpp
  src/controller_node.cpp
  src/params_file.cpp)
add_library(kitt::controller_node ALIAS kitt_controller_node)
# kitt::controller: everything (tests and tools that drive the node).
add_library(kitt::controller ALIAS kitt_controller_node)
target_include_directories(kitt_controller_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kitt_controller_node
  PUBLIC kitt::controller_core kitt::core kitt::codec kitt::lcmtypes PkgConfig::LCM
  PRIVATE yaml-cpp kitt::options)

add_executable(kitt-controller src/main.cpp)
kitt_setup_source(src/main.cpp)
target_link_libraries(kitt-controller PRIVATE kitt::bus kitt::controller_node kitt::config CLI11::CLI11
  kitt::options)

