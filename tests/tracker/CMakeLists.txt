# Tests of the tracking-unit firmware.
if(TARGET paonav_tracker)
  paonav_add_test(NAME tracker_unit_tests LABEL unit
    SOURCES encoder_test.cpp strip_encoder_test.cpp control_options_test.cpp frame_timing_test.cpp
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

# The libcamera backend's own parts, against Debian's libcamera.
if(TARGET paonav_tracker_libcamera)
  paonav_add_test(NAME tracker_libcamera_tests LABEL unit
    SOURCES libcamera_backend_test.cpp
    LIBS paonav_tracker_libcamera)
endif()

# ... and against the Raspberry Pi fork built by tools/dev
# (PAONAV_LIBCAMERA_PREFIX): the same unit tests under a "libcamera_rpi."
# prefix, the shipped backend on libcamera's virtual camera, and the loopback
# through paonav-tracker-libcamera-rpi to the host pipeline.
if(TARGET paonav_tracker_rpi)
  add_executable(tracker_libcamera_rpi_tests libcamera_backend_test.cpp)
  target_link_libraries(tracker_libcamera_rpi_tests PRIVATE paonav_tracker_libcamera_rpi
                        GTest::gtest GTest::gtest_main paonav_build_flags)
  gtest_discover_tests(tracker_libcamera_rpi_tests TEST_PREFIX libcamera_rpi.
    PROPERTIES LABELS unit TIMEOUT 60 DISCOVERY_TIMEOUT 60)
  if(TARGET paonav_tracker_sim)
    paonav_add_test(NAME tracker_virtual_camera_source_tests LABEL integration TIMEOUT 120
      SOURCES virtual_camera_source_test.cpp
      LIBS paonav::tracker_rpi opencv_imgcodecs)
    if(TARGET paonav::host)
      paonav_add_test(NAME tracker_virtual_camera_loopback_tests LABEL integration TIMEOUT 180
        SOURCES virtual_camera_loopback_test.cpp
        LIBS paonav::host paonav::tracker_sim paonav::test_support opencv_imgcodecs opencv_imgproc)
      target_include_directories(tracker_virtual_camera_loopback_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/host)
      target_compile_definitions(tracker_virtual_camera_loopback_tests PRIVATE
        PAONAV_LIBCAMERA_PREFIX="${PAONAV_LIBCAMERA_PREFIX}")
      add_dependencies(tracker_virtual_camera_loopback_tests paonav-tracker-libcamera-rpi)
    endif()
  endif()
endif()
