// paonav-tracker as a process: the no-camera path and a full simulated
// stream (>= 57 fps at 1280x720 JPEG), clock probe, SIGTERM. Children are
// killed and reaped even when an assertion fails.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/transport.h"
#include "paonav/v1/device.pb.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/health.pb.h"

namespace paonav::tracker {
namespace {

const std::string kBinary = std::string(PAONAV_BINARY_DIR) + "/firmware-tracker/paonav-tracker";

// A child process with stderr captured to a file; killed and reaped on destruction.
class Child {
 public:
  explicit Child(const std::vector<std::string>& args) {
    char path[] = "/tmp/paonav-tracker-test-XXXXXX";
    const int fd = mkstemp(path);
    stderrPath_ = path;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fd, STDERR_FILENO);
      dup2(fd, STDOUT_FILENO);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(kBinary.c_str()));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      // Links are CURVE by default; these tests are about the camera path.
      static char plaintext[] = "--plaintext";
      argv.push_back(plaintext);
      argv.push_back(nullptr);
      execv(kBinary.c_str(), argv.data());
      _exit(127);
    }
    close(fd);
  }
  ~Child() {
    if (pid_ > 0 && !status_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    unlink(stderrPath_.c_str());
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // The exit status once it exited within timeoutMs.
  std::optional<int> wait(int timeoutMs) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeoutMs);
    while (!status_) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        status_ = st;
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return status_;
  }
  void signal(int sig) { kill(pid_, sig); }
  std::string output() const {
    std::ifstream in(stderrPath_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  pid_t pid_ = -1;
  std::string stderrPath_;
  std::optional<int> status_;
};

int freePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  close(s);
  return ntohs(a.sin_port);
}

TEST(TrackerProcessTest, WithoutACameraExitsQuicklyWithAClearMessage) {
  const auto start = std::chrono::steady_clock::now();
  Child child({"--camera", "libcamera", "--publish", "tcp://127.0.0.1:" + std::to_string(freePort()), "--control",
               "tcp://127.0.0.1:" + std::to_string(freePort())});
  const auto status = child.wait(10'000);
  ASSERT_TRUE(status.has_value()) << "still running after 10 s: " << child.output();
  EXPECT_TRUE(WIFEXITED(*status));
  EXPECT_NE(WEXITSTATUS(*status), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
  const std::string out = child.output();
  EXPECT_NE(out.find("no camera found"), std::string::npos) << out;
  EXPECT_NE(out.find("saw"), std::string::npos) << out;  // says what it saw
}

// Writes a config file for one test; removed with the object.
class TempConfig {
 public:
  explicit TempConfig(const std::string& text) {
    char p[] = "/tmp/paonav-tracker-conf-XXXXXX";
    const int fd = mkstemp(p);
    path_ = p;
    if (write(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size())) path_.clear();
    close(fd);
  }
  ~TempConfig() { unlink(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(TrackerProcessTest, CommandLineFlagsOverrideTheConfigFile) {
  // The file asks for the simulation; --camera libcamera wins, so on this
  // camera-less machine the program must report no camera.
  TempConfig config("[camera]\nsource = \"sim\"\nfps = 60\n");
  ASSERT_FALSE(config.path().empty());
  Child child({"--config", config.path(), "--camera", "libcamera", "--publish",
               "tcp://127.0.0.1:" + std::to_string(freePort()), "--control",
               "tcp://127.0.0.1:" + std::to_string(freePort())});
  const auto status = child.wait(10'000);
  ASSERT_TRUE(status.has_value());
  EXPECT_NE(WEXITSTATUS(*status), 0);
  EXPECT_NE(child.output().find("no camera found"), std::string::npos) << child.output();
}

TEST(TrackerProcessTest, ABadConfigFileNamesTheKey) {
  TempConfig config("[camera]\nfsp = 60\n");
  ASSERT_FALSE(config.path().empty());
  Child child({"--config", config.path()});
  const auto status = child.wait(5000);
  ASSERT_TRUE(status.has_value());
  EXPECT_NE(WEXITSTATUS(*status), 0);
  EXPECT_NE(child.output().find("camera.fsp"), std::string::npos) << child.output();
}

TEST(TrackerProcessTest, StreamsRawGray8FramesWithPackedRows) {
  const std::string pub = "tcp://127.0.0.1:" + std::to_string(freePort());
  Child child({"--camera", "sim", "--fps", "30", "--size", "320x240", "--encoding", "raw", "--publish", pub,
               "--control", "tcp://127.0.0.1:" + std::to_string(freePort())});
  auto sub = Subscriber::connect({pub}, {"frame"}, videoSocketOptions());
  ASSERT_TRUE(sub.ok());
  const Clock& clock = MonotonicClock::instance();
  const TimeNs deadline = clock.now() + secToNs(15);
  int frames = 0;
  while (frames < 5 && clock.now() < deadline) {
    auto m = sub->receive(200);
    ASSERT_TRUE(m.ok());
    if (!m->has_value()) continue;
    v1::CameraFrame f;
    ASSERT_TRUE(f.ParseFromString((*m)->payload));
    EXPECT_EQ(f.encoding(), v1::PIXEL_ENCODING_GRAY8);
    EXPECT_EQ(f.width(), 320u);
    EXPECT_EQ(f.height(), 240u);
    EXPECT_EQ(f.stride(), 320u);
    EXPECT_EQ(f.data().size(), 320u * 240u);
    EXPECT_EQ(f.jpeg_quality(), 0u);
    EXPECT_EQ(f.frame_duration_us(), 33333u);
    ++frames;
  }
  EXPECT_EQ(frames, 5) << child.output();
  child.signal(SIGINT);
  const auto status = child.wait(5000);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(WEXITSTATUS(*status), 0);
}

TEST(TrackerProcessTest, RejectsBadArgumentsWithAnError) {
  Child child({"--camera", "webcam"});
  const auto status = child.wait(5000);
  ASSERT_TRUE(status.has_value());
  EXPECT_NE(WEXITSTATUS(*status), 0);
  EXPECT_NE(child.output().find("webcam"), std::string::npos) << child.output();
}

TEST(TrackerProcessTest, PrintsItsVersion) {
  Child child({"--version"});
  const auto status = child.wait(5000);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(WEXITSTATUS(*status), 0);
  EXPECT_NE(child.output().find("paonav-tracker"), std::string::npos);
}

TEST(TrackerProcessTest, StreamsSimulatedFramesAtSixtyFpsAndStopsOnSigterm) {
  const std::string pub = "tcp://127.0.0.1:" + std::to_string(freePort());
  const std::string ctl = "tcp://127.0.0.1:" + std::to_string(freePort());
  Child child({"--camera", "sim", "--fps", "60", "--size", "1280x720", "--encoding", "jpeg", "--publish", pub,
               "--control", ctl, "--device-id", "tracker-test"});
  auto sub = Subscriber::connect({pub}, {"frame", "health"}, videoSocketOptions());
  ASSERT_TRUE(sub.ok());

  // Wait for the first frame (startup renders the background, binds sockets).
  const Clock& clock = MonotonicClock::instance();
  std::optional<TimeNs> first;
  const TimeNs startupDeadline = clock.now() + secToNs(15);
  while (!first && clock.now() < startupDeadline) {
    auto m = sub->receive(200);
    ASSERT_TRUE(m.ok());
    if (m->has_value() && (*m)->topic == "frame") first = clock.now();
    ASSERT_FALSE(child.wait(0).has_value()) << child.output();
  }
  ASSERT_TRUE(first.has_value()) << "no frame within 15 s: " << child.output();

  constexpr double kWindowS = 4.0;
  uint64_t frames = 0, lastSeq = 0, healths = 0;
  std::optional<std::pair<double, uint64_t>> firstCpu, lastCpu;  // (uptime s, cpu ms)
  bool increasing = true;
  const TimeNs end = *first + secToNs(kWindowS);
  v1::CameraFrame f;
  while (clock.now() < end) {
    auto m = sub->receive(100);
    ASSERT_TRUE(m.ok());
    if (!m->has_value()) continue;
    if ((*m)->topic == "health") {
      v1::DeviceHealth h;
      ASSERT_TRUE(h.ParseFromString((*m)->payload));
      EXPECT_EQ(h.header().device_id(), "tracker-test");
      EXPECT_EQ(h.header().role(), v1::DEVICE_ROLE_TRACKER);
      lastCpu = std::make_pair(h.uptime_s(), h.counters().at("cpu_time_ms"));
      // The simulator's own cost, reported apart from the tracker's.
      EXPECT_TRUE(h.counters().count("sim_render_cpu_ms"));
      if (!firstCpu) firstCpu = lastCpu;
      ++healths;
      continue;
    }
    ASSERT_TRUE(f.ParseFromString((*m)->payload));
    if (frames > 0 && f.header().sequence() <= lastSeq) increasing = false;
    lastSeq = f.header().sequence();
    ++frames;
    EXPECT_EQ(f.width(), 1280u);
    EXPECT_EQ(f.height(), 720u);
    EXPECT_EQ(f.encoding(), v1::PIXEL_ENCODING_JPEG);
    EXPECT_EQ(f.header().role(), v1::DEVICE_ROLE_TRACKER);
    EXPECT_LE(f.header().capture_time_ns(), f.header().publish_time_ns());
    // The simulated camera hands a frame over once its exposure has ended
    // (capture is its middle), and the tracker publishes it after that.
    EXPECT_GE(f.ready_time_ns(), f.header().capture_time_ns() + static_cast<int64_t>(f.exposure_us()) * 1000 / 2);
    EXPECT_LE(f.ready_time_ns(), f.header().publish_time_ns());
  }
  const double fps = static_cast<double>(frames) / kWindowS;
  EXPECT_GE(fps, 57.0) << child.output();
  EXPECT_TRUE(increasing);
  EXPECT_GE(healths, 3u);
  RecordProperty("received_fps", std::to_string(fps));
  double cpuPercent = 0;
  if (firstCpu && lastCpu && lastCpu->first > firstCpu->first)
    cpuPercent = 0.1 * static_cast<double>(lastCpu->second - firstCpu->second) / (lastCpu->first - firstCpu->first);
  RecordProperty("cpu_percent", std::to_string(cpuPercent));
  std::printf("received %.1f fps over %.0f s, last frame %zu bytes, tracker CPU %.0f %% of one core\n", fps,
              kWindowS, f.data().size(), cpuPercent);

  // Clock probe on the control socket while streaming.
  auto req = Requester::connect(ctl);
  ASSERT_TRUE(req.ok());
  v1::DeviceRequest probe;
  probe.mutable_clock_probe()->set_probe_id(11);
  probe.mutable_clock_probe()->set_host_send_ns(clock.now());
  auto answer = req->request(probe.SerializeAsString(), 3000);
  ASSERT_TRUE(answer.ok()) << answer.error().describe();
  v1::DeviceReply reply;
  ASSERT_TRUE(reply.ParseFromString(*answer));
  ASSERT_TRUE(reply.has_clock_echo());
  EXPECT_EQ(reply.clock_echo().probe_id(), 11u);
  EXPECT_EQ(reply.clock_echo().device_id(), "tracker-test");
  EXPECT_EQ(reply.clock_echo().session_id(), f.header().session_id());

  child.signal(SIGTERM);
  const auto status = child.wait(5000);
  ASSERT_TRUE(status.has_value()) << "did not stop within 5 s of SIGTERM";
  EXPECT_TRUE(WIFEXITED(*status));
  EXPECT_EQ(WEXITSTATUS(*status), 0) << child.output();
}

}  // namespace
}  // namespace paonav::tracker
