# One folder per module, mirrored from the sources.
foreach(module core solver thermography calibration diagnosis reports cli robustness)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
