# Tests, one folder per component. Labels: unit, integration, hil.
add_subdirectory(support)
add_subdirectory(common)
foreach(sub marker tracker host daemon hil validate)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
