# Loopback hardware-in-the-loop suite (label hil): the three real programs on
# simulated devices over TCP on 127.0.0.1. Runs after the other labels, one
# test at a time (tools/dev test, tools/dev hil, ctest -L hil).
if(TARGET paonavd AND TARGET paonav-tracker AND TARGET paonav-marker AND TARGET paonav-scenario)
  add_library(paonav_hil_support STATIC loopback_system.cpp)
  target_include_directories(paonav_hil_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(paonav_hil_support PUBLIC paonav::test_support paonav::common PRIVATE paonav_build_flags)
  paonav_add_test(NAME hil_tests LABEL hil TIMEOUT 300
    SOURCES workflow_hil_test.cpp occlusion_hil_test.cpp faults_hil_test.cpp network_hil_test.cpp
            flip_hil_test.cpp security_hil_test.cpp trust_hil_test.cpp hil_checks.cpp
    LIBS paonav_hil_support paonav::host)
  add_dependencies(hil_tests paonavd paonav-tracker paonav-marker paonav-scenario)
endif()
