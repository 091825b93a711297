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
# Probes of the accuracy claims (adversarial review of issue 15): each failing
# test is an open finding.
if(TARGET paonav-validate)
  paonav_add_test(NAME validate_accuracy_adversary_tests LABEL integration TIMEOUT 600
    SOURCES accuracy_adversary_test.cpp
    LIBS paonav::validate)
endif()
# The study's error model without rendering (needs the runner: the paper
# modes' filter options, the reference's angles).
if(TARGET paonav-validate)
  paonav_add_test(NAME validate_error_model_tests LABEL unit
    SOURCES error_model_test.cpp
    LIBS paonav::validate)
endif()
