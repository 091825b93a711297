# paonav-recording (inspect, export) and paonav-replay (the host core again).
if(NOT TARGET paonav_recording)  # the host side only (common/CMakeLists.txt)
  return()
endif()
add_library(paonav_record_tools STATIC recording_set.cpp export.cpp replay.cpp)
target_include_directories(paonav_record_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(paonav_record_tools
  PUBLIC paonav::recording paonav_daemon_core
  PRIVATE paonav_build_flags $<IF:$<TARGET_EXISTS:tomlplusplus::tomlplusplus>,tomlplusplus::tomlplusplus,PkgConfig::TOMLPP>)

add_executable(paonav-recording recording_main.cpp)
target_link_libraries(paonav-recording PRIVATE paonav_record_tools paonav_build_flags)
add_executable(paonav-replay replay_main.cpp)
target_link_libraries(paonav-replay PRIVATE paonav_record_tools paonav_build_flags)
install(TARGETS paonav-recording paonav-replay RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT host)
