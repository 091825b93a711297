if(TARGET paonav::validate)
  paonav_add_test(NAME validate_unit_tests LABEL unit
    SOURCES statistics_test.cpp study_test.cpp box_plot_test.cpp
    LIBS paonav::validate)
endif()
