# Tests of the tracking-unit firmware.
if(TARGET paonav_tracker_sim)
  paonav_add_test(NAME tracker_sim_tests LABEL unit
    SOURCES scene_renderer_test.cpp
    LIBS paonav::tracker_sim opencv_aruco opencv_imgproc)
endif()
