#include <gtest/gtest.h>

#include <csignal>
#include <thread>

#include "paonav/testing/child_process.h"
#include "paonav/testing/ports.h"

namespace paonav::testing {
namespace {

TEST(ChildProcess, ReportsExitCodeAndCapturesOutput) {
  auto p = ChildProcess::start({"/bin/sh", "-c", "echo hello; exit 3"}, "/tmp/paonav-child-test.log");
  ASSERT_TRUE(p.ok()) << p.error().describe();
  auto st = p->wait(std::chrono::milliseconds(5000));
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(ChildProcess::exitCode(*st), 3);
  EXPECT_EQ(p->log(), "hello\n");
}

TEST(ChildProcess, StopEndsAProgramThatIgnoresNothingAndKillsOneThatIgnoresTerm) {
  auto a = ChildProcess::start({"/bin/sleep", "30"}, "/tmp/paonav-child-a.log");
  ASSERT_TRUE(a.ok());
  auto st = a->stop(std::chrono::milliseconds(2000));
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(ChildProcess::exitCode(*st), -SIGTERM);
  auto b = ChildProcess::start({"/bin/sh", "-c", "trap '' TERM; echo ready; while :; do sleep 0.05; done"},
                               "/tmp/paonav-child-b.log");
  ASSERT_TRUE(b.ok());
  for (int i = 0; i < 200 && b->log().find("ready") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  auto st2 = b->stop(std::chrono::milliseconds(200));
  ASSERT_TRUE(st2.has_value());
  EXPECT_EQ(ChildProcess::exitCode(*st2), -SIGKILL);
}

TEST(ChildProcess, MissingProgramIsNotFound) {
  auto p = ChildProcess::start({"/nonexistent/prog"}, "/tmp/paonav-child-c.log");
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.error().code, ErrorCode::kNotFound);
}

TEST(Ports, FreePortIsUsable) {
  const int port = freeTcpPort();
  EXPECT_GT(port, 1024);
  EXPECT_EQ(loopbackEndpoint(port), "tcp://127.0.0.1:" + std::to_string(port));
}

}  // namespace
}  // namespace paonav::testing
