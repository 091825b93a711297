# Host tools: paonav-marker-gen, paonav-calibrate-camera, paonav-latency's breakdown.
if(TARGET paonav::marker_gen)
  find_package(OpenCV REQUIRED COMPONENTS core aruco imgcodecs)
  paonav_add_test(NAME marker_gen_tests LABEL unit
    SOURCES marker_gen_test.cpp
    LIBS paonav::marker_gen ${OpenCV_LIBS})
  find_program(PAONAV_TOOLS_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(PAONAV_TOOLS_PYTHON)
    add_test(NAME MarkerGen.SvgGeometry
             COMMAND ${PAONAV_TOOLS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/marker_gen_svg_test.py
                     $<TARGET_FILE:paonav-marker-gen>)
    set_tests_properties(MarkerGen.SvgGeometry PROPERTIES LABELS unit TIMEOUT 60)
  endif()
  add_dependencies(marker_gen_tests paonav-marker-gen)
endif()
if(TARGET paonav::calibrate_camera)
  paonav_add_test(NAME calibrate_camera_tests LABEL unit TIMEOUT 240
    SOURCES calibrate_camera_test.cpp charuco_render.cpp
    LIBS paonav::calibrate_camera paonav::daemon_core)
  add_dependencies(calibrate_camera_tests paonav-calibrate-camera)
endif()
if(TARGET paonav::latency_breakdown)
  paonav_add_test(NAME latency_breakdown_tests LABEL unit
    SOURCES stage_breakdown_test.cpp
    LIBS paonav::latency_breakdown)
endif()
# paonav-recording export, its frames played by the tracker's image source.
if(TARGET paonav_record_tools AND TARGET paonav_tracker_core)
  find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
  paonav_add_test(NAME record_export_tests LABEL unit
    SOURCES record_export_test.cpp
    LIBS paonav_record_tools paonav_tracker_core ${OpenCV_LIBS})
endif()
