#pragma once
// Free TCP ports on 127.0.0.1 for programs that must be told their port on
// the command line (a ZeroMQ "tcp://127.0.0.1:*" bind is better where the
// caller can read the chosen port back).

#include <string>

namespace paonav::testing {

// A port that was free a moment ago (bound to 0, read back, released).
int freeTcpPort();
std::string loopbackEndpoint(int port);  // "tcp://127.0.0.1:PORT"

}  // namespace paonav::testing
