# paonav: the command-line client of paonavd (status, watch, calibrate,
# register, track, reset, target). Needs only the wire contract and common.
add_library(paonav_cli_lib STATIC client.cpp render.cpp truth_compare.cpp keygen.cpp watch_silence.cpp)
target_include_directories(paonav_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(paonav_cli_lib PUBLIC paonav::common PRIVATE paonav_build_flags)

add_executable(paonav main.cpp)
target_link_libraries(paonav PRIVATE paonav_cli_lib paonav_build_flags)
install(TARGETS paonav RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT host)
