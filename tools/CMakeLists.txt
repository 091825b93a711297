# Host-side tools (CLI, validation study, benchmarks) and the dev script.
foreach(sub scenario cli validate bench marker_gen calibrate_camera web record latency)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
