// paonavd with [igtl] enabled, read as 3D Slicer reads it (OpenIGTLink's own
// client classes): every fragment TRANSFORM is one of the nav states paonavd
// just published, STATUS names the nav mode, and once the output is not live
// the transforms stop and STATUS says why.
#include <gtest/gtest.h>

#include <atomic>
#include <deque>
#include <mutex>
#include <thread>

#include "igtl_client.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/daemon.h"
#include "paonav/v1/nav.pb.h"
#include "test_support.h"
#include "tracking_state.h"

namespace paonav::daemon {
namespace {

using namespace test;
constexpr int kW = 320, kH = 180;

class IgtlDaemon : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    writeTrackingState(dir_ / "state");
    devices_ = std::make_unique<FakeDevices>(kW, kH);
    devices_->showMarker(7, 80);  // the saved session's marker, in view: optical tracking
    DaemonConfig c = fakeDevicesConfig(*devices_, dir_, kW, kH);
    c.staleTimeoutMs = 150;
    c.igtl.enabled = true;
    c.igtl.port = 0;
    c.igtl.rateHz = 50.0;
    c.igtl.statusPeriodS = 0.2;
    auto d = Daemon::create(c);
    ASSERT_TRUE(d.ok()) << d.error().describe();
    daemon_ = std::move(d).value();
    ASSERT_GT(daemon_->igtlPort(), 0);
    threads_.emplace_back([this] { (void)daemon_->run(&stop_); });
    threads_.emplace_back([this] {
      while (!stop_) {
        devices_->step();
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    });
    auto nav = Subscriber::connect({daemon_->navEndpoint()}, {"nav"});
    ASSERT_TRUE(nav.ok());
    threads_.emplace_back([this, sub = std::make_shared<Subscriber>(std::move(nav).value())] {
      while (!stop_) {
        auto m = sub->receive(5);
        if (!m.ok() || !*m) continue;
        v1::NavState n;
        if (!n.ParseFromString((*m)->payload)) continue;
        std::lock_guard lock(mutex_);
        recent_.push_back(n);
        if (recent_.size() > 200) recent_.pop_front();
      }
    });
  }
  void TearDown() override {
    stop_ = true;
    for (auto& t : threads_) t.join();
    daemon_.reset();
    std::filesystem::remove_all(dir_);
  }

  // The largest element difference between the transform and the nearest of
  // the nav states published lately, and whether that state was live.
  std::pair<double, bool> nearestNav(const igtl::Matrix4x4& m) {
    std::lock_guard lock(mutex_);
    double best = 1e9;
    bool live = false;
    for (const auto& n : recent_) {
      if (!n.has_fragment_rotation_p()) continue;
      const auto q = fromProto(n.fragment_rotation_p());
      if (!q.ok()) continue;
      const Mat3 r = q->toRotationMatrix();
      double worst = 0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(m[i][j] - r(i, j)));
      if (worst < best) {
        best = worst;
        live = n.live();
      }
    }
    return {best, live};
  }
  std::optional<v1::NavState> latestNav() {
    std::lock_guard lock(mutex_);
    if (recent_.empty()) return std::nullopt;
    return recent_.back();
  }

  std::filesystem::path dir_;
  std::unique_ptr<FakeDevices> devices_;
  std::unique_ptr<Daemon> daemon_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::deque<v1::NavState> recent_;
};

TEST_F(IgtlDaemon, SlicerSeesTheNavStateWhileLiveAndAStatusOnceItIsNot) {
  IgtlClient client(daemon_->igtlPort());
  ASSERT_TRUE(client.connected());
  // Resumed tracking: live once the marker is seen again.
  std::optional<Received> ok;
  for (int i = 0; i < 1000 && !(ok && ok->device == "paonav" && ok->code == igtl::StatusMessage::STATUS_OK); ++i)
    ok = client.next();
  ASSERT_TRUE(ok && ok->code == igtl::StatusMessage::STATUS_OK)
      << "never live: " << (latestNav() ? latestNav()->reason() : std::string("no nav state"));
  int transforms = 0, statusOk = 0;
  double worst = 0;
  const TimeNs until = MonotonicClock::instance().now() + secToNs(3.0);
  while (MonotonicClock::instance().now() < until) {
    auto r = client.next();
    ASSERT_TRUE(r.has_value()) << "no OpenIGTLink message within 3 s";
    if (r->device == "FragmentToAPP") {
      ASSERT_EQ(r->type, "TRANSFORM");
      const auto [diff, live] = nearestNav(r->matrix);
      EXPECT_TRUE(live) << "a transform of a nav state that was not live";
      worst = std::max(worst, diff);
      ++transforms;
    } else if (r->device == "paonav" && r->code == igtl::StatusMessage::STATUS_OK) {
      const auto n = latestNav();
      ASSERT_TRUE(n.has_value());
      EXPECT_EQ(r->errorName, v1::NavMode_Name(n->mode()).substr(std::string("NAV_MODE_").size()));
      ++statusOk;
    }
  }
  EXPECT_GE(transforms, 50) << "the fragment at 50 Hz for 3 s";
  EXPECT_GE(statusOk, 5);
  // float matrix elements of a published quaternion
  EXPECT_LT(worst, 1e-5);

  // The marker board goes silent: STALE, then no transform at all.
  devices_->imuOn = false;
  std::optional<Received> stale;
  for (int i = 0; i < 400 && !(stale && stale->errorName == "STALE"); ++i) stale = client.next();
  ASSERT_TRUE(stale.has_value() && stale->errorName == "STALE");
  EXPECT_EQ(stale->code, igtl::StatusMessage::STATUS_TIME_OUT);
  EXPECT_FALSE(stale->text.empty()) << "STATUS says why it is not live";
  for (int i = 0; i < 5; ++i) {
    const auto r = client.next();
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->type, "STATUS") << r->device << " sent while not live";
  }
}

}  // namespace
}  // namespace paonav::daemon
