# kitt_lcm_types(TARGET <name> JAR <jar path> FILES <.lcm files>)
# Runs lcm-gen into the build tree (never the source tree): C++ headers (with bounds checks added
# to their decoders) for an INTERFACE target that needs only lcm_coretypes.h, pure-Python classes
# for the report tools, and, when a JDK is present, Java classes packed into a jar for lcm-spy.
function(kitt_lcm_types)
  cmake_parse_arguments(ARG "" "TARGET;JAR;PACKAGE" "FILES" ${ARGN})
  set(cpp_dir ${CMAKE_BINARY_DIR}/lcmtypes/cpp)
  set(java_dir ${CMAKE_BINARY_DIR}/lcmtypes/java)
  set(class_dir ${CMAKE_BINARY_DIR}/lcmtypes/classes)
  set(python_dir ${CMAKE_BINARY_DIR}/lcmtypes/python)
  set(headers "")
  set(java_sources "")
  foreach(file IN LISTS ARG_FILES)
    get_filename_component(type ${file} NAME_WE)
    list(APPEND headers ${cpp_dir}/${ARG_PACKAGE}/${type}.hpp)
    list(APPEND java_sources ${java_dir}/${ARG_PACKAGE}/${type}.java)
  endforeach()
  # lcm-gen's C++ decoders get the bounds checks they lack (KittLcmGuard.cmake).
  set(guard ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/KittLcmGuard.cmake)
  add_custom_command(
    OUTPUT ${headers}
    COMMAND ${KITT_LCM_GEN} --cpp-std c++11 -x --cpp-hpath ${cpp_dir} ${ARG_FILES}
    COMMAND ${CMAKE_COMMAND} -DDIR=${cpp_dir}/${ARG_PACKAGE} -P ${guard}
    DEPENDS ${ARG_FILES} ${guard}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "lcm-gen: C++ types of package ${ARG_PACKAGE}"
    VERBATIM)
  add_custom_target(${ARG_TARGET}_gen DEPENDS ${headers})
  add_library(${ARG_TARGET} INTERFACE)
  add_dependencies(${ARG_TARGET} ${ARG_TARGET}_gen)
  target_include_directories(${ARG_TARGET} SYSTEM INTERFACE ${cpp_dir})
  target_include_directories(${ARG_TARGET} SYSTEM INTERFACE ${LCM_INCLUDE_DIRS})

  # Pure-Python classes (lcm-gen -p needs no lcm module) for the report tools that read logs.
  set(python_stamp ${python_dir}/${ARG_PACKAGE}/__init__.py)
  add_custom_command(
    OUTPUT ${python_stamp}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${python_dir}
    COMMAND ${KITT_LCM_GEN} -p --ppath ${python_dir} ${ARG_FILES}
    DEPENDS ${ARG_FILES}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "lcm-gen: Python types of package ${ARG_PACKAGE} (for reports)"
    VERBATIM)
  add_custom_target(${ARG_TARGET}_py ALL DEPENDS ${python_stamp})

  if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE)
    execute_process(COMMAND ${PKG_CONFIG_EXECUTABLE} --variable=classpath lcm-java
      OUTPUT_VARIABLE lcm_jar OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(NOT lcm_jar)
      set(lcm_jar /usr/share/java/lcm.jar)
    endif()
    add_custom_command(
      OUTPUT ${ARG_JAR}
      COMMAND ${CMAKE_COMMAND} -E rm -rf ${java_dir} ${class_dir}
      COMMAND ${KITT_LCM_GEN} -j --jpath ${java_dir} ${ARG_FILES}
      COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${lcm_jar} -d ${class_dir} ${java_sources}
      COMMAND ${Java_JAR_EXECUTABLE} cf ${ARG_JAR} -C ${class_dir} .
      DEPENDS ${ARG_FILES}
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
      COMMENT "lcm-gen + javac: ${ARG_JAR} for lcm-spy"
      VERBATIM)
    add_custom_target(${ARG_TARGET}_jar ALL DEPENDS ${ARG_JAR})
  else()
    message(WARNING "kitt: no JDK found (javac, jar); ${ARG_JAR} for lcm-spy is not built")
  endif()
endfunction()
