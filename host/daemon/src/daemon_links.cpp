// paonavd's view of its links below the messages: the socket monitors
// (a failed CURVE handshake on a device link is a rogue on the device's port
// or a device that refuses paonavd's key, and is invisible otherwise) and the
// device clock offsets' steps. Both end in securityEvent (log + audit, rate
// limited) and in the links' reasons and health.
#include <cmath>

#include "paonav/common/log.h"
#include "paonav/daemon/daemon.h"

namespace paonav::daemon {

Status Daemon::attachMonitors() {
  auto attach = [](auto& owner, std::optional<SocketMonitor>* out, const char* what) -> Status {
    auto m = SocketMonitor::attach(owner->socket());
    if (!m.ok()) return m.error().wrap(std::string("monitoring the ") + what + " socket");
    out->emplace(std::move(m).value());
    return okStatus();
  };
  PAONAV_TRY(attach(trackerSub_, &trackerSubMonitor_, "tracker"));
  PAONAV_TRY(attach(markerSub_, &markerSubMonitor_, "marker"));
  // The devices' first handshakes may have happened already: do them again, watched.
  PAONAV_TRY(trackerSub_->reconnect());
  PAONAV_TRY(markerSub_->reconnect());
  PAONAV_TRY(attach(nav_, &navMonitor_, "nav"));
  PAONAV_TRY(attach(commands_, &commandMonitor_, "command"));
  return okStatus();
}

void Daemon::onSocketEvent(const SocketSource& source, const SocketEvent& e, TimeNs now) {
  bool& up = socketUp_[source.label];
  if (e.kind == SocketEvent::Kind::kHandshakeSucceeded) {
    up = true;
    if (source.link && !source.link->transportProblem(source.socket).empty()) {
      PAONAV_LOG(kInfo, source.label) << "handshake succeeded with " << e.endpoint << ": "
                                      << source.link->transportProblem(source.socket) << " is over";
      source.link->clearTransportProblem(source.socket);
    }
    return;
  }
  if (e.kind == SocketEvent::Kind::kDisconnected) {
    // Only the loss of an established device connection is news (a failed
    // handshake disconnects too, and clients of the servers come and go).
    if (up && source.link) {
      uint64_t suppressed = 0;
      if (!securityLimiter_.allow("peer_disconnected/" + source.label, now, &suppressed)) {
        ++counters_.securityEventsSuppressed;
      } else {
        ++counters_.securityEvents;
        AuditFields f{{"socket", source.label}, {"peer", e.endpoint}, {"device", source.link->name()}};
        if (suppressed > 0) f.emplace_back("suppressed", std::to_string(suppressed));
        securityEvent("peer_disconnected", f);
      }
    }
    up = false;
    return;
  }
  if (!e.handshakeFailure()) return;
  // The ZAP handler already reports refused client keys on the servers.
  if (!source.client && e.kind == SocketEvent::Kind::kAuthRefused) return;
  const std::string text = e.describe(source.client);
  if (source.link) {
    ++(source.link == &trackerLink_ ? counters_.trackerHandshakeFailures : counters_.markerHandshakeFailures);
    source.link->setTransportProblem(source.socket, source.label + " " + text);
  } else {
    ++counters_.clientHandshakeFailures;
  }
  uint64_t suppressed = 0;
  if (!securityLimiter_.allow("handshake_failed/" + source.label, now, &suppressed)) {
    ++counters_.securityEventsSuppressed;
    return;
  }
  ++counters_.securityEvents;
  AuditFields f{{"socket", source.label}, {"peer", e.endpoint}, {"event", e.kindName()}, {"reason", text}};
  if (source.link) f.emplace_back("device_id", source.link->deviceId());
  if (suppressed > 0) f.emplace_back("suppressed", std::to_string(suppressed));
  securityEvent("handshake_failed", f);
}

void Daemon::drainSocketEvents(TimeNs now) {
  auto drain = [&](std::optional<SocketMonitor>& m, const SocketSource& source) {
    if (!m) return;
    for (const SocketEvent& e : m->drain()) onSocketEvent(source, e, now);
  };
  drain(trackerSubMonitor_, {&trackerLink_, LinkSocket::kData, "tracker", true});
  drain(markerSubMonitor_, {&markerLink_, LinkSocket::kData, "marker", true});
  drain(navMonitor_, {nullptr, LinkSocket::kData, "nav", false});
  drain(commandMonitor_, {nullptr, LinkSocket::kData, "command", false});
  for (auto [prober, link, label] : {std::tuple{trackerProber_.get(), &trackerLink_, "tracker control"},
                                     std::tuple{markerProber_.get(), &markerLink_, "marker control"}}) {
    if (!prober) continue;
    for (const SocketEvent& e : prober->takeEvents()) onSocketEvent({link, LinkSocket::kControl, label, true}, e, now);
  }
}

void Daemon::reportClockChanges(TimeNs now) {
  for (auto [clock, link] : {std::pair{&trackerClock_, &trackerLink_}, std::pair{&markerClock_, &markerLink_}}) {
    const auto change = clock->takeChange();
    if (!change) continue;
    // Learning the offset, or the probes taking over from the one-way bound
    // within a few milliseconds, is routine; a step is worth an audit entry:
    // every capture time of that device moved with it.
    const bool step = change->wasValid && std::abs(change->toNs - change->fromNs) >= clock->options().reportStep;
    if (step) {
      inputSecurityEvent("clock_offset_changed", *link, change->describe(), now);
    } else {
      PAONAV_LOG(kInfo, link->name()) << link->name() << " clock " << change->describe();
    }
  }
}

}  // namespace paonav::daemon
