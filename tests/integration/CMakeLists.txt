# Tests labelled 'integration': one folder per area, each owning its CMakeLists.txt.
foreach(area IN ITEMS core codec sim controller learner fri session tools teach faults multihost)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
