# Host: the core library paonav::host (detection, pose, fusion, calibration,
# registration, tracking; pure computation) and, in daemon/, paonavd.
# The host core adds its library here; the daemon folder is picked up as it appears.
add_library(paonav_host_contract INTERFACE)
target_include_directories(paonav_host_contract INTERFACE include)
target_link_libraries(paonav_host_contract INTERFACE paonav::common)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/CMakeLists.txt)
  add_subdirectory(daemon)
endif()
