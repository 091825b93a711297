# The wire contract: one library, paonav::proto, linked by all three programs.
set(PAONAV_PROTOS
  paonav/v1/header.proto paonav/v1/frame.proto paonav/v1/imu.proto
  paonav/v1/health.proto paonav/v1/nav.proto paonav/v1/clock.proto
  paonav/v1/command.proto paonav/v1/device.proto paonav/v1/state.proto
  paonav/v1/recording.proto)

set(gen_cpp ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(gen_py  ${CMAKE_CURRENT_BINARY_DIR}/python)
set(srcs "")
set(hdrs "")
set(pys "")
foreach(p ${PAONAV_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" stem ${p})
  list(APPEND srcs ${gen_cpp}/${stem}.pb.cc)
  list(APPEND hdrs ${gen_cpp}/${stem}.pb.h)
  list(APPEND pys  ${gen_py}/${stem}_pb2.py)
endforeach()
list(TRANSFORM PAONAV_PROTOS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE abs_protos)

# protoc runs on the build machine even when cross compiling (Protobuf_PROTOC_EXECUTABLE).
add_custom_command(
  OUTPUT ${srcs} ${hdrs} ${pys}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_cpp} ${gen_py}/paonav/v1
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I ${CMAKE_CURRENT_SOURCE_DIR}
          --cpp_out=${gen_cpp} --python_out=${gen_py} ${abs_protos}
  COMMAND ${CMAKE_COMMAND} -E touch ${gen_py}/paonav/__init__.py ${gen_py}/paonav/v1/__init__.py
  DEPENDS ${abs_protos}
  COMMENT "protoc: paonav.v1 (C++ and Python)"
  VERBATIM)

add_library(paonav_proto STATIC ${srcs})
add_library(paonav::proto ALIAS paonav_proto)
target_include_directories(paonav_proto SYSTEM PUBLIC ${gen_cpp})
target_link_libraries(paonav_proto PUBLIC protobuf::libprotobuf)
set_target_properties(paonav_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Python modules: import paonav.v1.nav_pb2 with PYTHONPATH=<build>/proto/python.
add_custom_target(paonav_proto_python ALL DEPENDS ${pys})
