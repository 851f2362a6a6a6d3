# Each process has a *_core library (the math and the step functions: Eigen, kitt::core, no LCM)
# and a *_node library (the LCM edge: message conversions, subscriptions). kitt_core_layer() makes
# the first half of that rule a build error instead of a convention.
#
# kitt_core_layer(<core target> NODE <node target> [FORBID <name>...])
#   At the end of the configure (so a link added later anywhere is seen too), walks the link
#   closure of <core target> (LINK_LIBRARIES and INTERFACE_LINK_LIBRARIES, through aliases and
#   $<LINK_ONLY:>) and fails when it reaches LCM: the runtime (PkgConfig::LCM), the generated
#   message types (kitt_lcmtypes), the message codec (kitt_codec) or the bus helper (kitt_bus),
#   or one of the extra FORBID names (e.g. yaml-cpp for the controller). The message names
#   <node target> as the place such a dependency belongs. Each core also has a
#   *_core_no_lcm_test built against it alone, which fails to compile when an LCM header is
#   reachable through the core's include paths.
function(kitt_core_layer target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "NODE" "FORBID")
  if(NOT arg_NODE)
    message(FATAL_ERROR "kitt_core_layer(${target}): NODE <node target> is required")
  endif()
  string(JOIN "|" extra ${arg_FORBID})
  set(pattern "(^|::|_)(LCM|lcm|lcmtypes|kitt_lcmtypes|codec|kitt_codec|bus|kitt_bus)$")
  if(extra)
    set(pattern "${pattern}|(^|::)(${extra})$")
  endif()
  # The arguments of a deferred call are expanded when it runs, at the top level: expand them now.
  cmake_language(EVAL CODE "cmake_language(DEFER DIRECTORY [[${CMAKE_SOURCE_DIR}]] CALL \
    _kitt_check_core_layer [[${target}]] [[${arg_NODE}]] [[${pattern}]])")
endfunction()

function(_kitt_check_core_layer target node pattern)
  set(queue ${target})
  set(seen "")
  while(queue)
    list(POP_FRONT queue item)
    if(item IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${item})
    if(item MATCHES "${pattern}")
      message(FATAL_ERROR "${target} links ${item}: a *_core library stays free of LCM and of "
        "the message types (cmake/KittLayers.cmake); that dependency belongs in ${node}")
    endif()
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
  endwhile()
endfunction()
