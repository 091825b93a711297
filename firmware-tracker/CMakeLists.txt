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

pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
# The board runs Raspberry Pi OS, whose libcamera is the Raspberry Pi fork
# (0.5 and later; each 0.X is a new ABI). A tracker built for the board
# against anything older (Debian's arm64 0.0.3) would not start there.
if(CMAKE_CROSSCOMPILING AND LIBCAMERA_VERSION VERSION_LESS 0.5)
  message(FATAL_ERROR "paonav-tracker for the board found libcamera ${LIBCAMERA_VERSION} (${LIBCAMERA_LIBDIR}); "
          "it must build against the Raspberry Pi libcamera >= 0.5 that Raspberry Pi OS ships: "
          "`tools/dev cross` cross-builds it from ../shared/third-party and puts it first on PKG_CONFIG_PATH")
endif()
# The runtime package of that ABI, by the name Raspberry Pi OS gives it
# (libcamera0.7 for libcamera.so.0.7): the tracker package depends on it.
string(REGEX MATCH "^[0-9]+\\.[0-9]+" paonav_libcamera_abi "${LIBCAMERA_VERSION}")
set(PAONAV_LIBCAMERA_PACKAGE "libcamera${paonav_libcamera_abi} (>= ${LIBCAMERA_VERSION})" CACHE INTERNAL
    "Debian dependency of the tracker package on its libcamera")
set(PAONAV_LIBCAMERA_LIBDIR "${LIBCAMERA_LIBDIR}" CACHE INTERNAL "Where the tracker's libcamera is (packaging)")
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)

if(PAONAV_TRACKER_SIM)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc aruco imgcodecs videoio)
  # The scene renderer: also used by the host's detection tests and benchmarks.
  add_library(paonav_tracker_sim STATIC src/sim/scene_renderer.cpp src/sim/sim_source.cpp)
  add_library(paonav::tracker_sim ALIAS paonav_tracker_sim)
  target_include_directories(paonav_tracker_sim PUBLIC include)
  target_include_directories(paonav_tracker_sim SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(paonav_tracker_sim
    PUBLIC paonav::common opencv_core opencv_imgproc opencv_aruco
    PRIVATE paonav_build_flags)
  set(image_source src/images/image_source.cpp)
else()
  set(image_source src/images/image_source_unsupported.cpp)
endif()

# Everything of the firmware except main() and the libcamera backend, so
# tests drive it directly and the backend links against either libcamera.
add_library(paonav_tracker_core STATIC
  src/encoder.cpp src/strip_encoder.cpp src/streamer.cpp src/control_server.cpp src/tracker_options.cpp
  src/tracker_app.cpp src/source_factory.cpp src/camera/frame_timing.cpp ${image_source})
target_include_directories(paonav_tracker_core PUBLIC include)
target_link_libraries(paonav_tracker_core
  PUBLIC paonav::common PkgConfig::TURBOJPEG
  PRIVATE paonav_build_flags)
if(PAONAV_TRACKER_SIM)
  target_compile_definitions(paonav_tracker_core PRIVATE PAONAV_TRACKER_SIM=1)
  target_link_libraries(paonav_tracker_core PUBLIC paonav::tracker_sim PRIVATE opencv_imgcodecs opencv_videoio)
else()
  target_compile_definitions(paonav_tracker_core PRIVATE PAONAV_TRACKER_SIM=0)
endif()

# The libcamera backend against one libcamera (an imported target). Its
# detail header exposes libcamera types, so the library is PUBLIC on it.
set(paonav_tracker_camera_sources
  src/camera/libcamera_source.cpp src/camera/camera_controls.cpp src/camera/buffer_source.cpp)
function(paonav_tracker_camera_backend name libcamera_target)
  add_library(${name} STATIC ${paonav_tracker_camera_sources})
  target_include_directories(${name} PUBLIC include)
  target_link_libraries(${name} PUBLIC paonav_tracker_core ${libcamera_target} PRIVATE paonav_build_flags)
endfunction()

# The firmware: Debian's (or the board's) libcamera found by pkg-config.
paonav_tracker_camera_backend(paonav_tracker_libcamera PkgConfig::LIBCAMERA)
add_library(paonav_tracker INTERFACE)
add_library(paonav::tracker ALIAS paonav_tracker)
target_link_libraries(paonav_tracker INTERFACE paonav_tracker_core paonav_tracker_libcamera)

# PAONAV_LIBCAMERA_PREFIX: a second libcamera (tools/dev builds the Raspberry
# Pi fork, the API Raspberry Pi OS ships, into a cache). The backend and a
# second executable, paonav-tracker-libcamera-rpi, are built against it with
# its RPATH; the rest of the firmware is the same static library. Only the
# backend's three files compile twice.
set(PAONAV_LIBCAMERA_PREFIX "" CACHE PATH "Install prefix of a second libcamera (tests build against it too)")
if(PAONAV_LIBCAMERA_PREFIX)
  find_library(PAONAV_LIBCAMERA_RPI_LIB camera PATHS "${PAONAV_LIBCAMERA_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
  find_library(PAONAV_LIBCAMERA_RPI_BASE camera-base PATHS "${PAONAV_LIBCAMERA_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
  add_library(paonav_libcamera_rpi INTERFACE)
  target_include_directories(paonav_libcamera_rpi SYSTEM INTERFACE "${PAONAV_LIBCAMERA_PREFIX}/include/libcamera")
  target_link_libraries(paonav_libcamera_rpi INTERFACE ${PAONAV_LIBCAMERA_RPI_LIB} ${PAONAV_LIBCAMERA_RPI_BASE})
  paonav_tracker_camera_backend(paonav_tracker_libcamera_rpi paonav_libcamera_rpi)
  add_library(paonav_tracker_rpi INTERFACE)
  add_library(paonav::tracker_rpi ALIAS paonav_tracker_rpi)
  target_link_libraries(paonav_tracker_rpi INTERFACE paonav_tracker_core paonav_tracker_libcamera_rpi)
  add_executable(paonav-tracker-libcamera-rpi main.cpp)
  target_link_libraries(paonav-tracker-libcamera-rpi PRIVATE paonav::tracker_rpi paonav_build_flags)
  set_target_properties(paonav-tracker-libcamera-rpi PROPERTIES BUILD_RPATH "${PAONAV_LIBCAMERA_PREFIX}/lib")
endif()

add_executable(paonav-tracker main.cpp)
target_link_libraries(paonav-tracker PRIVATE paonav::tracker paonav_build_flags)
install(TARGETS paonav-tracker RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tracker)
# GCC 12 reports a false -Wnull-dereference inside CLI11's option parsing
# (std::vector<std::string> relocation inlined into main); ours is clean.
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
