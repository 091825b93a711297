# paonav-validate: the paper's plastic-bone study, replicated in simulation
# through the same host core as the daemon.
if(NOT PAONAV_BUILD_HOST)
  return()
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(nlohmann_json REQUIRED)

# The default study is the TOML file itself, embedded at build time, so the
# documented file and the built-in default can never disagree.
set(study_cpp ${CMAKE_CURRENT_BINARY_DIR}/default_study.cpp)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/studies/paper.toml study_text)
file(CONFIGURE OUTPUT ${study_cpp} CONTENT
"// Generated from tools/validate/studies/paper.toml.\nnamespace paonav::validate {\nconst char* defaultStudyToml() {\n  return R\"paonav_study(@study_text@)paonav_study\";\n}\n}  // namespace paonav::validate\n" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS studies/paper.toml)

add_library(paonav_validate STATIC src/statistics.cpp src/box_plot.cpp src/study.cpp src/report.cpp src/budget.cpp ${study_cpp})
add_library(paonav::validate ALIAS paonav_validate)
target_include_directories(paonav_validate PUBLIC include)
target_link_libraries(paonav_validate PUBLIC paonav::common nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::CAIRO paonav_build_flags)

# The runner drives the host core on rendered frames: it needs the simulated camera.
if(TARGET paonav::tracker_sim AND TARGET paonav::host)
  target_sources(paonav_validate PRIVATE src/runner.cpp src/imu_source.cpp)
  # The product's paths: TurboJPEG frames (tracker core's encoder) and the
  # BNO055 at register level (the marker's simulated chip and driver).
  target_link_libraries(paonav_validate PUBLIC paonav::host PRIVATE paonav::tracker_sim paonav_tracker_core paonav::marker)
  add_executable(paonav-validate main.cpp)
  target_link_libraries(paonav-validate PRIVATE paonav::validate CLI11::CLI11 Threads::Threads paonav_build_flags)
  install(TARGETS paonav-validate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT host)
endif()
