# paonav::common — rotations, time, transport, config, logging, scenario.
# No OpenCV, no hardware: the marker firmware links it as is. libsystemd for
# sd_notify: all three programs are Type=notify units with a watchdog.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
add_library(paonav_common STATIC
  src/result.cpp src/rotation.cpp src/clock.cpp src/log.cpp src/signals.cpp
  src/atomic_file.cpp src/transport.cpp src/config.cpp src/acetabular.cpp
  src/geometry.cpp src/noise.cpp src/scenario.cpp src/scenario_file.cpp
  src/proto_util.cpp src/aruco_dictionary.cpp src/curve_keys.cpp src/zap_handler.cpp src/link_security.cpp
  src/socket_monitor.cpp
  src/systemd_notify.cpp src/realtime.cpp)
add_library(paonav::common ALIAS paonav_common)
target_include_directories(paonav_common PUBLIC include)
target_link_libraries(paonav_common
  PUBLIC paonav::proto Eigen3::Eigen PkgConfig::ZMQ Threads::Threads
  PRIVATE paonav_build_flags PkgConfig::SYSTEMD $<IF:$<TARGET_EXISTS:tomlplusplus::tomlplusplus>,tomlplusplus::tomlplusplus,PkgConfig::TOMLPP>)
if(TARGET cppzmq)
  target_link_libraries(paonav_common PUBLIC cppzmq)
endif()

# The session recording format (DESIGN §8): its own library so the firmwares
# (and their arm64 cross build) do not need ISA-L, which computes the CRC32C.
# Only where the host is built: the boards never read or write recordings.
if(PAONAV_BUILD_HOST)
  pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal)
  add_library(paonav_recording STATIC src/crc32c.cpp src/recording_format.cpp src/recording_writer.cpp)
  add_library(paonav::recording ALIAS paonav_recording)
  target_link_libraries(paonav_recording PUBLIC paonav::common PRIVATE PkgConfig::ISAL paonav_build_flags)
endif()
