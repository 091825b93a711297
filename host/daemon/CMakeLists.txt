# paonavd: the daemon library (workflow state machine, device links, clock
# sync, persistence, runtime) and its thin main.
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# HMAC-SHA256 of the state files and the host key (libsodium-dev).
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_package(nlohmann_json REQUIRED)
# Debian's libopenigtlink-dev: a CMake config without targets, the library in /usr/lib.
find_package(OpenIGTLink REQUIRED NO_MODULE PATHS /usr/lib/openigtlink)
find_library(PAONAV_IGTL_LIBRARY OpenIGTLink HINTS ${OpenIGTLink_LIBRARY_DIRS} REQUIRED)
add_library(paonav_openigtlink INTERFACE)
target_include_directories(paonav_openigtlink SYSTEM INTERFACE ${OpenIGTLink_INCLUDE_DIRS})
target_link_libraries(paonav_openigtlink INTERFACE ${PAONAV_IGTL_LIBRARY})
add_library(paonav::openigtlink ALIAS paonav_openigtlink)

# Everything but main: the tests drive it in-process.
add_library(paonav_daemon_core STATIC
  src/config.cpp src/intrinsics_file.cpp src/jpeg_decoder.cpp src/device_link.cpp
  src/clock_sync.cpp src/state_store.cpp src/calibration_session.cpp src/workflow.cpp
  src/workflow_state.cpp src/audit_file.cpp src/audit_log.cpp src/daemon.cpp src/daemon_inputs.cpp src/daemon_audit.cpp
  src/daemon_links.cpp src/igtl_server.cpp src/nav_detection.cpp src/frame_timing.cpp src/config_toml.cpp
  src/daemon_recording.cpp src/imu_freeze_check.cpp src/frame_content.cpp)
add_library(paonav::daemon_core ALIAS paonav_daemon_core)
target_include_directories(paonav_daemon_core PUBLIC include)
target_link_libraries(paonav_daemon_core
  PUBLIC paonav::common paonav::recording paonav::host nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::SODIUM PkgConfig::TURBOJPEG paonav::openigtlink paonav_build_flags)

add_executable(paonavd main.cpp)
target_link_libraries(paonavd PRIVATE paonav_daemon_core paonav_build_flags)
install(TARGETS paonavd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR} COMPONENT host)
