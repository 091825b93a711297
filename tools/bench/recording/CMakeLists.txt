# What recording costs paonavd's loop: RecordingWriter::append (serialize,
# frame, CRC32C, queue) per envelope, the writer thread writing behind it.
if(NOT TARGET paonav_recording)  # the host side only (common/CMakeLists.txt)
  return()
endif()
add_executable(paonav-bench-recording recording_bench.cpp)
target_link_libraries(paonav-bench-recording PRIVATE paonav::recording benchmark::benchmark paonav_build_flags)
set_target_properties(paonav-bench-recording PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools/bench)
