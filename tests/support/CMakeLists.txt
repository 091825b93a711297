# Helpers for tests that start real programs: child processes that never
# outlive the test, free loopback ports, paths to the built binaries.
add_library(paonav_test_support STATIC src/child_process.cpp src/ports.cpp)
add_library(paonav::test_support ALIAS paonav_test_support)
target_include_directories(paonav_test_support PUBLIC include)
target_link_libraries(paonav_test_support PUBLIC paonav::common PRIVATE paonav_build_flags)
target_compile_definitions(paonav_test_support PUBLIC PAONAV_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")

# The loopback rig: the real paonav-tracker, paonav-marker and paonavd on
# simulated devices over 127.0.0.1 (the hil suite, paonav-latency).
add_library(paonav_loopback STATIC src/loopback_system.cpp)
add_library(paonav::loopback ALIAS paonav_loopback)
target_link_libraries(paonav_loopback PUBLIC paonav_test_support paonav::common PRIVATE paonav_build_flags)
