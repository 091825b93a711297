paonav_add_test(NAME common_unit_tests LABEL unit
  SOURCES rotation_test.cpp acetabular_test.cpp config_test.cpp scenario_test.cpp
          atomic_file_test.cpp proto_util_test.cpp
  LIBS paonav::common)
paonav_add_test(NAME common_transport_tests LABEL integration
  SOURCES transport_test.cpp
  LIBS paonav::common)
paonav_add_test(NAME test_support_tests LABEL unit
  SOURCES child_process_test.cpp
  LIBS paonav::test_support)
