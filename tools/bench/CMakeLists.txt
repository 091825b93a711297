# Benchmarks (Google Benchmark): they print figures and never assert timings.
# One folder per component; `tools/dev bench` runs every paonav-bench-* binary.
if(PAONAV_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    file(GLOB subs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
    foreach(sub ${subs})
      if(IS_DIRECTORY ${sub} AND EXISTS ${sub}/CMakeLists.txt)
        add_subdirectory(${sub})
      endif()
    endforeach()
  endif()
endif()
