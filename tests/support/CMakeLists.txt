# Helpers for tests that start real programs: child processes that never
# outlive the test, free loopback ports, paths to the built binaries.
add_library(paonav_test_support STATIC src/child_process.cpp src/ports.cpp)
add_library(paonav::test_support ALIAS paonav_test_support)
target_include_directories(paonav_test_support PUBLIC include)
target_link_libraries(paonav_test_support PUBLIC paonav::common PRIVATE paonav_build_flags)
target_compile_definitions(paonav_test_support PUBLIC PAONAV_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")
