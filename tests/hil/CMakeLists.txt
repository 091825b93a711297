# Loopback hardware-in-the-loop suite (label hil): the three real programs on
# simulated devices over TCP on 127.0.0.1. Runs after the other labels, one
# test at a time (tools/dev test, tools/dev hil, ctest -L hil).
if(TARGET paonavd AND TARGET paonav-tracker AND TARGET paonav-marker AND TARGET paonav-scenario)
  paonav_add_test(NAME hil_tests LABEL hil TIMEOUT 300
    SOURCES workflow_hil_test.cpp occlusion_hil_test.cpp faults_hil_test.cpp network_hil_test.cpp
            flip_hil_test.cpp security_hil_test.cpp recording_hil_test.cpp trust_hil_test.cpp hil_checks.cpp
    LIBS paonav::loopback paonav::host paonav_record_tools)
  add_dependencies(hil_tests paonavd paonav-tracker paonav-marker paonav-scenario)
endif()
