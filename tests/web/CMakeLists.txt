# paonav-web and the Python example client.
if(TARGET paonav_web_lib)
  paonav_add_test(NAME web_unit_tests LABEL unit SOURCES web_command_test.cpp web_options_test.cpp adversary_web_test.cpp
    LIBS paonav_web_lib paonav::proto)
endif()

find_program(PAONAV_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(PAONAV_DEBIAN_PYTHON)
  # The example client against NavStates from the generated modules (~3 s).
  add_test(NAME WebExamples.NavClientPrintsTheNavState
           COMMAND ${PAONAV_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/nav_client_test.py
                   ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(WebExamples.NavClientPrintsTheNavState PROPERTIES LABELS integration TIMEOUT 120)
  # The real page in headless Chromium over the whole loopback system (~75 s).
  if(TARGET paonav-web AND TARGET paonavd AND TARGET paonav-tracker AND TARGET paonav-marker)
    add_test(NAME WebDisplay.PageFollowsTheNavStreamInHeadlessChromium
             COMMAND ${PAONAV_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/web_display_test.py
                     --build ${PROJECT_BINARY_DIR} --screenshot ${PROJECT_BINARY_DIR}/tests/web/paonav-web.png)
    set_tests_properties(WebDisplay.PageFollowsTheNavStreamInHeadlessChromium PROPERTIES LABELS hil TIMEOUT 300)
  endif()
endif()
