# paonavd and the paonav CLI.
pkg_check_modules(TURBOJPEG_TEST REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(SODIUM_TEST REQUIRED IMPORTED_TARGET libsodium)
paonav_add_test(NAME daemon_unit_tests LABEL unit
  SOURCES workflow_test.cpp workflow_trust_test.cpp audit_log_test.cpp daemon_parts_test.cpp recording_config_test.cpp imu_freeze_check_test.cpp
          frame_content_test.cpp
  LIBS paonav_daemon_core PkgConfig::TURBOJPEG_TEST PkgConfig::SODIUM_TEST)
paonav_add_test(NAME daemon_integration_tests LABEL integration TIMEOUT 180
  SOURCES daemon_integration_test.cpp input_integrity_test.cpp
  LIBS paonav_daemon_core paonav::test_support paonav_record_tools)
# The process tests run the real programs.
add_dependencies(daemon_integration_tests paonavd paonav)
paonav_add_test(NAME daemon_demo_tests LABEL hil TIMEOUT 400
  SOURCES demo_end_to_end_test.cpp
  LIBS paonav::common)
add_dependencies(daemon_demo_tests paonavd paonav)
if(TARGET paonav-tracker AND TARGET paonav-marker AND TARGET paonav-scenario)
  add_dependencies(daemon_demo_tests paonav-tracker paonav-marker paonav-scenario)
endif()
paonav_add_test(NAME igtl_server_tests LABEL integration TIMEOUT 120
  SOURCES igtl_server_test.cpp
  LIBS paonav_daemon_core paonav::openigtlink)
paonav_add_test(NAME daemon_igtl_tests LABEL integration TIMEOUT 120
  SOURCES daemon_igtl_test.cpp
  LIBS paonav_daemon_core paonav::openigtlink paonav::test_support)
