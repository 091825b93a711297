# firmware-tracker: paonav-tracker, the tracking unit's camera firmware.
#
# PAONAV_TRACKER_SIM builds the simulated camera (the scene renderer) and the
# image-replay backend, the only parts that need OpenCV. A cross build for the
# board turns it off by default: Debian's libopencv-dev is not multi-arch
# co-installable, and the board has no use for it.
if(NOT DEFINED PAONAV_TRACKER_SIM)
  if(CMAKE_CROSSCOMPILING)
    set(paonav_tracker_sim_default OFF)
  else()
    set(paonav_tracker_sim_default ON)
  endif()
  option(PAONAV_TRACKER_SIM "Build the simulated camera and image replay (needs OpenCV)" ${paonav_tracker_sim_default})
endif()

if(PAONAV_TRACKER_SIM)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc aruco imgcodecs videoio)
  # The scene renderer: also used by the host's detection tests and benchmarks.
  add_library(paonav_tracker_sim STATIC src/sim/scene_renderer.cpp)
  add_library(paonav::tracker_sim ALIAS paonav_tracker_sim)
  target_include_directories(paonav_tracker_sim PUBLIC include)
  target_include_directories(paonav_tracker_sim SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(paonav_tracker_sim
    PUBLIC paonav::common opencv_core opencv_imgproc opencv_aruco
    PRIVATE paonav_build_flags)
endif()
