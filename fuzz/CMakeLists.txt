# libFuzzer targets (DESIGN §8: every decoder of bytes from a network or a
# disk has one). Configured only with -DPAONAV_FUZZ=ON and clang; `tools/dev
# fuzz` builds them in build-fuzz/ and runs each for a bounded time.
#
# paonav_add_fuzzer(NAME LIBS...) builds fuzz/NAME.cpp (NAME ends in _fuzz)
# against LIBS, with libFuzzer's main, ASan and UBSan, and the shared
# LLVMFuzzerInitialize (support/fuzz_init.cpp). A new target is one line.

add_library(paonav_fuzz_support STATIC support/fuzz_support.cpp)
target_include_directories(paonav_fuzz_support PUBLIC support)
target_link_libraries(paonav_fuzz_support PUBLIC paonav::common PRIVATE paonav_build_flags)
# An object library, not part of the static one: nothing references
# LLVMFuzzerInitialize by name, so a static library would leave it out.
add_library(paonav_fuzz_init OBJECT support/fuzz_init.cpp)
target_link_libraries(paonav_fuzz_init PRIVATE paonav_fuzz_support paonav_build_flags)

function(paonav_add_fuzzer name)
  if(NOT name MATCHES "_fuzz$")
    message(FATAL_ERROR "paonav_add_fuzzer: '${name}' must end in _fuzz (tools/dev fuzz runs build-fuzz/fuzz/*_fuzz)")
  endif()
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} paonav_fuzz_init paonav_fuzz_support paonav_build_flags)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

# Wire messages, through the daemon's own admission and validation.
paonav_add_fuzzer(camera_frame_fuzz paonav::daemon_core)
paonav_add_fuzzer(imu_sample_fuzz paonav::daemon_core)
paonav_add_fuzzer(command_fuzz paonav::daemon_core)
paonav_add_fuzzer(device_health_fuzz paonav::daemon_core)
# Files on disk.
paonav_add_fuzzer(state_file_fuzz paonav::daemon_core)
paonav_add_fuzzer(intrinsics_fuzz paonav::daemon_core)
paonav_add_fuzzer(daemon_config_fuzz paonav::daemon_core)
paonav_add_fuzzer(tracker_config_fuzz paonav_tracker_core)
paonav_add_fuzzer(marker_config_fuzz paonav::marker)
paonav_add_fuzzer(web_config_fuzz paonav_web_lib)
paonav_add_fuzzer(key_file_fuzz paonav::common)
paonav_add_fuzzer(scenario_fuzz paonav::common)
paonav_add_fuzzer(study_fuzz paonav::validate)
paonav_add_fuzzer(recording_reader_fuzz paonav::recording)

# Writes the protobuf seeds of fuzz/corpus/ from real messages (not a fuzzer):
#   build-fuzz/fuzz/paonav-fuzz-seeds fuzz/corpus
add_executable(paonav-fuzz-seeds seeds.cpp)
target_link_libraries(paonav-fuzz-seeds PRIVATE paonav_tracker_core paonav::marker paonav::daemon_core paonav_fuzz_support paonav_build_flags)
