paonav_add_test(NAME cli_render_tests LABEL unit SOURCES clock_text_test.cpp adversary_render_test.cpp watch_silence_test.cpp LIBS paonav_cli_lib)
