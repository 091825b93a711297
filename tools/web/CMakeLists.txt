# paonav-web: the browser display (civetweb HTTP + WebSocket gateway) and its page.
# Debian's civetweb CMake config also imports the civetweb server binary
# (another package), so the library and header are found directly.
# Host-side program: not part of a board's (cross) build.
if(NOT PAONAV_BUILD_HOST)
  return()
endif()
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
add_library(paonav_civetweb INTERFACE)
target_link_libraries(paonav_civetweb INTERFACE ${CIVETWEB_LIBRARY})
target_include_directories(paonav_civetweb SYSTEM INTERFACE ${CIVETWEB_INCLUDE_DIR})
find_package(nlohmann_json REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)

add_library(paonav_web_lib STATIC web_options.cpp web_command.cpp web_server.cpp page_guard.cpp gateway.cpp gray_jpeg.cpp)
target_include_directories(paonav_web_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(paonav_web_lib
  PUBLIC paonav::common paonav_civetweb nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::TURBOJPEG paonav_build_flags)

add_executable(paonav-web main.cpp)
# GCC 12 reports a false -Wnull-dereference inside CLI11's option parsing, as
# for paonav-tracker's main.
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
target_link_libraries(paonav-web PRIVATE paonav_web_lib paonav_build_flags)

# The page ships with the program: copied next to the binary in the build
# tree (found as <bin dir>/www) and installed to share/paonav/www.
file(GLOB paonav_web_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/www/*)
set(www_out "")
foreach(f ${paonav_web_files})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/www/${n}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${CMAKE_CURRENT_BINARY_DIR}/www/${n}
    DEPENDS ${f} VERBATIM)
  list(APPEND www_out ${CMAKE_CURRENT_BINARY_DIR}/www/${n})
endforeach()
add_custom_target(paonav_web_page ALL DEPENDS ${www_out})
add_dependencies(paonav-web paonav_web_page)

install(TARGETS paonav-web RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT host)
install(FILES ${paonav_web_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/paonav/www COMPONENT host)
