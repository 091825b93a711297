paonav_add_test(NAME common_unit_tests LABEL unit
  SOURCES rotation_test.cpp acetabular_test.cpp config_test.cpp scenario_test.cpp
          atomic_file_test.cpp proto_util_test.cpp bounded_table_test.cpp
  LIBS paonav::common)
paonav_add_test(NAME common_transport_tests LABEL integration
  SOURCES transport_test.cpp socket_monitor_test.cpp
  LIBS paonav::common)
paonav_add_test(NAME common_link_security_tests LABEL integration
  SOURCES link_security_test.cpp
  LIBS paonav::common)
paonav_add_test(NAME test_support_tests LABEL unit
  SOURCES child_process_test.cpp
  LIBS paonav::test_support)
# Debian's interpreter, where python3-protobuf is installed (not a pyenv shim).
find_program(PAONAV_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(PAONAV_DEBIAN_PYTHON)
  add_test(NAME ProtoPythonBindings.EncodeLikeCpp
           COMMAND ${PAONAV_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_bindings_test.py)
  set_tests_properties(ProtoPythonBindings.EncodeLikeCpp PROPERTIES LABELS unit
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/proto/python")
endif()
if(TARGET paonav_recording)  # built with the host only
  paonav_add_test(NAME recording_format_tests LABEL unit
    SOURCES recording_format_test.cpp recording_writer_test.cpp
    LIBS paonav::recording)
endif()
