# paonav-bench: one Google Benchmark binary for every stage of the frame path
# (detection against OpenCV, JPEG decode, pose, filters, the whole per-frame
# host path, the tracker's encoder and renderer). It prints figures and
# ratios and never asserts a timing. `tools/dev bench` runs it.
if(PAONAV_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND AND TARGET paonav_daemon_core AND TARGET paonav_tracker AND TARGET paonav_tracker_sim)
    add_executable(paonav-bench
      main.cpp support/bench_support.cpp
      host/detection_frames.cpp host/detection_bench.cpp host/stage_bench.cpp host/frame_path_bench.cpp
      tracker/encoder_bench.cpp tracker/render_bench.cpp)
    target_include_directories(paonav-bench PRIVATE support host)
    target_link_libraries(paonav-bench PRIVATE paonav::daemon_core paonav::host paonav::tracker paonav::tracker_sim
                          benchmark::benchmark paonav_build_flags)
    target_compile_definitions(paonav-bench PRIVATE PAONAV_TRACKER_SIM=1)
    set_target_properties(paonav-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
  endif()
endif()
