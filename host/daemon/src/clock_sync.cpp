#include "paonav/daemon/clock_sync.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "paonav/common/log.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/transport.h"
#include "paonav/v1/device.pb.h"

namespace paonav::daemon {

void ClockSync::addProbe(TimeNs t1, TimeNs t2, TimeNs t3, TimeNs t4, uint64_t sessionId) {
  // The device's answer time is the middle of its receive/send stamps.
  const host::ClockProbe probe{t1, t2 + (t3 - t2) / 2, t4};
  std::lock_guard lock(mutex_);
  if (estimator_.addProbe(sessionId, probe).ok()) ++probeCount_;
}

void ClockSync::addTimeout() {
  std::lock_guard lock(mutex_);
  ++timeoutCount_;
}

void ClockSync::observeOneWay(TimeNs devicePublish, TimeNs hostReceive) {
  const TimeNs bound = devicePublish - hostReceive;
  std::lock_guard lock(mutex_);
  if (!haveOneWay_ || bound > oneWay_) oneWay_ = bound;
  haveOneWay_ = true;
}

void ClockSync::reset() {
  std::lock_guard lock(mutex_);
  estimator_.reset();
  haveOneWay_ = false;
}

ClockEstimate ClockSync::estimate() const {
  std::lock_guard lock(mutex_);
  ClockEstimate e;
  e.probes = probeCount_;
  e.timeouts = timeoutCount_;
  if (auto best = estimator_.estimate()) {
    e.valid = true;
    e.fromProbes = true;
    e.offsetNs = best->offsetNs;
    e.uncertaintyNs = best->uncertaintyNs;
  } else if (haveOneWay_) {
    e.valid = true;
    e.offsetNs = oneWay_;
  }
  return e;
}

TimeNs ClockSync::toHost(TimeNs deviceTime) const { return deviceTime - estimate().offsetNs; }

void ProbeInbox::push(const ProbeResult& r) {
  std::lock_guard lock(mutex_);
  results_.push_back(r);
}

std::vector<ProbeResult> ProbeInbox::take() {
  std::lock_guard lock(mutex_);
  return std::exchange(results_, {});
}

void applyProbe(ClockSync& sync, const ProbeResult& r) {
  if (r.timeout) sync.addTimeout();
  else sync.addProbe(r.t1, r.t2, r.t3, r.t4, r.sessionId);
}

ClockProber::ClockProber(std::string endpoint, ProbeInbox* inbox, double periodMs, double timeoutMs, SocketOptions options)
    : endpoint_(std::move(endpoint)), options_(std::move(options)), inbox_(inbox), periodMs_(periodMs), timeoutMs_(timeoutMs) {
  if (!endpoint_.empty()) thread_ = std::thread([this] { run(); });
}

ClockProber::~ClockProber() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ClockProber::run() {
  auto req = Requester::connect(endpoint_, options_);
  if (!req.ok()) {
    PAONAV_LOG(kError, "clock") << req.error().describe();
    return;
  }
  const auto& clock = MonotonicClock::instance();
  uint64_t id = 0;
  bool warnedTimeout = false;
  while (!stop_) {
    const TimeNs start = clock.now();
    v1::DeviceRequest probe;
    probe.mutable_clock_probe()->set_probe_id(++id);
    const TimeNs t1 = clock.now();
    probe.mutable_clock_probe()->set_host_send_ns(t1);
    auto reply = req->request(probe.SerializeAsString(), static_cast<int>(timeoutMs_));
    const TimeNs t4 = clock.now();
    if (reply.ok()) {
      v1::DeviceReply r;
      if (parseMessage(*reply, &r, 4096).ok() && r.has_clock_echo() && r.clock_echo().probe_id() == id) {
        const auto& e = r.clock_echo();
        inbox_->push({false, t1, e.device_receive_ns(), e.device_send_ns(), t4, e.session_id()});
        warnedTimeout = false;
      } else {
        PAONAV_LOG(kWarn, "clock") << endpoint_ << ": unexpected reply to a clock probe";
      }
    } else {
      inbox_->push({true});
      if (!warnedTimeout) {
        PAONAV_LOG(kDebug, "clock") << endpoint_ << ": " << reply.error().describe();
      }
      warnedTimeout = true;
    }
    // Sleep in small steps so that shutdown is quick.
    const TimeNs next = start + msToNs(periodMs_);
    while (!stop_ && clock.now() < next)
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min<int64_t>(20, std::max<int64_t>(1, (next - clock.now()) / kNsPerMs))));
  }
}

}  // namespace paonav::daemon
