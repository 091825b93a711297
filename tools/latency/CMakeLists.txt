# paonav-latency: end-to-end latency, drops and CPU of the loopback system
# (the hil rig, tests/support). Runs the programs of this build tree, so it
# is built only with the tests and not installed.
if(PAONAV_BUILD_TESTS AND PAONAV_BUILD_HOST AND PAONAV_BUILD_TRACKER AND PAONAV_BUILD_MARKER)
  find_package(nlohmann_json REQUIRED)
  # The per-stage breakdown read from paonavd's recording (unit-tested apart).
  add_library(paonav_latency_breakdown STATIC stage_breakdown.cpp)
  add_library(paonav::latency_breakdown ALIAS paonav_latency_breakdown)
  target_include_directories(paonav_latency_breakdown PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(paonav_latency_breakdown PUBLIC paonav::common PRIVATE paonav_build_flags)
  add_executable(paonav-latency main.cpp latency_stats.cpp page_client.cpp)
  target_link_libraries(paonav-latency PRIVATE paonav::loopback paonav::common paonav::latency_breakdown
                        paonav_record_tools nlohmann_json::nlohmann_json CLI11::CLI11 paonav_build_flags)
  add_dependencies(paonav-latency paonavd paonav-tracker paonav-marker paonav-scenario paonav-web)
  set_target_properties(paonav-latency PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/latency)
endif()
