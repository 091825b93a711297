# paonav-bench-detection: marker detection cost per frame, ours (ROI tracking
# mode and full-frame mode) against cv::aruco::detectMarkers (default and
# ArUco3) on the same rendered frames. Prints figures, asserts nothing.
if(TARGET paonav_host AND TARGET paonav_tracker_sim)
  add_executable(paonav-bench-detection detection_bench.cpp)
  target_link_libraries(paonav-bench-detection PRIVATE paonav::host paonav::tracker_sim benchmark::benchmark
                        paonav_build_flags)
  set_target_properties(paonav-bench-detection PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
endif()
