# Tests of the tracking-unit firmware.
if(TARGET paonav_tracker)
  paonav_add_test(NAME tracker_unit_tests LABEL unit
    SOURCES encoder_test.cpp control_options_test.cpp
    LIBS paonav::tracker)
  paonav_add_test(NAME tracker_process_tests LABEL integration TIMEOUT 180
    SOURCES tracker_process_test.cpp
    LIBS paonav::common)
  add_dependencies(tracker_process_tests paonav-tracker)
endif()
if(TARGET paonav_tracker_sim)
  paonav_add_test(NAME tracker_sim_tests LABEL unit
    SOURCES scene_renderer_test.cpp sim_source_test.cpp image_source_test.cpp
    LIBS paonav::tracker paonav::tracker_sim opencv_aruco opencv_imgproc opencv_imgcodecs opencv_videoio)
endif()
