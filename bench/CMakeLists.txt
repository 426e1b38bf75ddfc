# Benchmarks are programs, not tests: each module's file here adds its own executables.
foreach(module solver thermography calibration)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${module}.cmake)
  endif()
endforeach()
