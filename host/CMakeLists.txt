# Host: the core library paonav::host (detection, pose, fusion, calibration,
# registration, tracking; pure computation: no sockets, no threads) and, in
# daemon/, paonavd.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d aruco)

add_library(paonav_host STATIC
  src/pipeline.cpp
  src/time/imu_buffer.cpp src/time/clock_offset.cpp
  src/detection/marker_detector.cpp src/detection/edge_refine.cpp
  src/pose/planar_pose.cpp src/pose/corner_noise.cpp
  src/fusion/orientation_filter.cpp src/fusion/mekf_filter.cpp src/fusion/paper_filter.cpp
  src/fusion/simple_filters.cpp src/fusion/alignment_drift.cpp
  src/calibration/hand_eye.cpp src/calibration/pair_collector.cpp
  src/registration/app_registration.cpp
  src/tracking/tracking_reference.cpp)
add_library(paonav::host ALIAS paonav_host)
target_include_directories(paonav_host PUBLIC include)
target_link_libraries(paonav_host
  PUBLIC paonav::common paonav::proto ${OpenCV_LIBS}
  PRIVATE paonav_build_flags)
target_include_directories(paonav_host SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/CMakeLists.txt)
  add_subdirectory(daemon)
endif()
