#include "paonav/daemon/clock_sync.h"

#include <algorithm>
#include <chrono>
#include <utility>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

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
  TimeNs bound = 0;
  // A publish time near the int64 limits is no offset at all.
  if (__builtin_sub_overflow(devicePublish, hostReceive, &bound)) return;
  std::lock_guard lock(mutex_);
  oneWay_.push_back({hostReceive, bound});
  while (oneWay_.size() > options_.oneWayMaxKept ||
         (oneWay_.size() > 1 && hostReceive - oneWay_.front().receive > options_.oneWayWindow))
    oneWay_.pop_front();
  updateOneWayLocked();
}

void ClockSync::updateOneWayLocked() {
  haveOneWay_ = !oneWay_.empty();
  if (!haveOneWay_) return;
  std::vector<TimeNs> bounds;
  bounds.reserve(oneWay_.size());
  for (const OneWay& o : oneWay_) bounds.push_back(o.bound);
  // The rank-th largest (the smallest, while fewer are in the window).
  const size_t k = std::min(std::max<size_t>(options_.oneWayRank, 1), bounds.size()) - 1;
  std::nth_element(bounds.begin(), bounds.begin() + static_cast<std::ptrdiff_t>(k), bounds.end(), std::greater<>());
  oneWayBound_ = bounds[k];
}

void ClockSync::reset() {
  std::lock_guard lock(mutex_);
  estimator_.reset();
  oneWay_.clear();
  haveOneWay_ = false;
}

ClockEstimate ClockSync::estimateLocked() const {
  ClockEstimate e;
  e.probes = probeCount_;
  e.timeouts = timeoutCount_;
  if (auto best = estimator_.estimate()) {
    e.valid = true;
    e.fromProbes = true;
    e.offsetNs = best->offsetNs;
    e.uncertaintyNs = best->uncertaintyNs;
    e.disagreeingProbes = best->disagreeing;
  } else if (haveOneWay_) {
    e.valid = true;
    e.offsetNs = oneWayBound_;
  }
  return e;
}

ClockEstimate ClockSync::estimate() const {
  std::lock_guard lock(mutex_);
  return estimateLocked();
}

TimeNs ClockSync::toHost(TimeNs deviceTime) const { return deviceTime - estimate().offsetNs; }

std::optional<ClockChange> ClockSync::takeChange() {
  std::lock_guard lock(mutex_);
  const ClockEstimate now = estimateLocked();
  // Reset (a restart, or a re-learn after a run of refused timestamps): the
  // next valid estimate is compared with the last one reported, so a step
  // across the reset is reported too.
  if (!now.valid) return std::nullopt;
  const TimeNs step = now.offsetNs - reported_.offsetNs;
  if (reported_.valid && now.fromProbes == reported_.fromProbes && std::abs(step) < options_.reportStep)
    return std::nullopt;
  ClockChange c{reported_.valid, reported_.offsetNs, now.offsetNs, reported_.fromProbes, now.fromProbes};
  if (reported_.valid && std::abs(step) >= options_.reportStep) ++steps_;
  reported_ = now;
  return c;
}

uint64_t ClockSync::steps() const {
  std::lock_guard lock(mutex_);
  return steps_;
}

std::string ClockChange::describe() const {
  auto ms = [](TimeNs ns) {
    char b[40];
    std::snprintf(b, sizeof(b), "%+.1f ms", nsToMs(ns));
    return std::string(b);
  };
  auto source = [](bool probes) { return probes ? std::string("clock probes") : std::string("one-way bound"); };
  if (!wasValid) return "offset " + ms(toNs) + " (" + source(toProbes) + ")";
  return "offset " + ms(fromNs) + " (" + source(fromProbes) + ") -> " + ms(toNs) + " (" + source(toProbes) + ")";
}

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

void ClockProber::keep(std::vector<SocketEvent> events) {
  if (events.empty()) return;
  std::lock_guard lock(eventsMutex_);
  for (auto& e : events) {
    if (events_.size() >= kMaxEvents) {
      ++eventsDropped_;
      continue;
    }
    events_.push_back(std::move(e));
  }
}

std::vector<SocketEvent> ClockProber::takeEvents(uint64_t* dropped) {
  std::lock_guard lock(eventsMutex_);
  if (dropped) *dropped += eventsDropped_;
  eventsDropped_ = 0;
  return std::exchange(events_, {});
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
  // After req: destroyed first, while the socket it watches is still open.
  auto monitor = SocketMonitor::attach(req->socket());
  if (!monitor.ok()) PAONAV_LOG(kWarn, "clock") << endpoint_ << ": " << monitor.error().describe();
  else (void)req->reconnect();  // the first handshake, watched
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
    if (monitor.ok()) keep(monitor->drain());
    // Sleep in small steps so that shutdown is quick.
    const TimeNs next = start + msToNs(periodMs_);
    while (!stop_ && clock.now() < next)
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min<int64_t>(20, std::max<int64_t>(1, (next - clock.now()) / kNsPerMs))));
  }
}

}  // namespace paonav::daemon
