add_subdirectory(support)
foreach(layer IN ITEMS unit replay integration)
  add_subdirectory(${layer})
endforeach()
