if(TARGET paonav::validate)
  paonav_add_test(NAME validate_unit_tests LABEL unit
    SOURCES statistics_test.cpp study_test.cpp box_plot_test.cpp
    LIBS paonav::validate)
endif()
if(TARGET paonav-validate)
  paonav_add_test(NAME validate_study_tests LABEL integration TIMEOUT 300
    SOURCES study_run_test.cpp
    LIBS paonav::validate)
endif()
