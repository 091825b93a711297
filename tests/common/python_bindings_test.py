"""The generated Python modules speak the same wire format as the C++ side.

A pyzmq + protobuf client is a supported way to read paonav's streams; this
checks that the bindings import and that an ImuSample encodes to the same
golden bytes the C++ test (proto_util_test.cpp) pins down.
"""
import sys

from paonav.v1 import command_pb2, frame_pb2, imu_pb2, nav_pb2  # noqa: F401

GOLDEN = b"\x0a\x05\x0a\x01m\x18\x03\x12\x09\x09\x00\x00\x00\x00\x00\x00\xf0\x3f\x30\x05"

s = imu_pb2.ImuSample()
s.header.device_id = "m"
s.header.sequence = 3
s.q_r_i.w = 1.0
s.sys_status = 5
got = s.SerializeToString()
if got != GOLDEN:
    print(f"encoding differs: {got!r} != {GOLDEN!r}")
    sys.exit(1)

back = imu_pb2.ImuSample.FromString(GOLDEN)
assert back.header.sequence == 3 and back.q_r_i.w == 1.0
n = nav_pb2.NavState(mode=nav_pb2.NAV_MODE_TRACKING_IMU_ONLY, live=True)
assert nav_pb2.NavState.FromString(n.SerializeToString()).mode == nav_pb2.NAV_MODE_TRACKING_IMU_ONLY
c = command_pb2.Command(request_id=9)
c.register_app.window_s = 1.5
assert command_pb2.Command.FromString(c.SerializeToString()).WhichOneof("kind") == "register_app"
print("1 passed, 0 failed")
