#include "gateway.h"

#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstring>
#include <optional>

#include "gray_jpeg.h"
#include "paonav/common/clock.h"
#include "paonav/common/log.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/signals.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"
#include "web_command.h"

namespace paonav::web {

namespace {

constexpr size_t kMaxNavBytes = 64 << 10;
constexpr size_t kMaxHealthBytes = 64 << 10;
constexpr size_t kMaxFrameBytes = 32 << 20;
constexpr size_t kMaxReplyBytes = 1 << 20;
constexpr TimeNs kStatusPeriod = 100'000'000;  // gateway status to the page, 10 Hz
constexpr TimeNs kHealAfter = 2'000'000'000;   // a silent link is re-connected this often

double wallMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string protoJson(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(m, &out, o).ok()) return "null";
  return out;
}

std::string imageMessage(const v1::CameraFrame& f, const std::string& jpeg, double rxMs) {
  nlohmann::json h;
  h["sequence"] = f.header().sequence();
  h["session"] = std::to_string(f.header().session_id());
  h["capture_time_ns"] = std::to_string(f.header().capture_time_ns());
  h["device_id"] = f.header().device_id();
  h["width"] = f.width();
  h["height"] = f.height();
  h["gw_rx_ms"] = rxMs;
  const std::string head = h.dump();
  std::string out(4, '\0');
  const uint32_t n = static_cast<uint32_t>(head.size());
  for (int i = 0; i < 4; ++i) out[static_cast<size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += head;
  out += jpeg;
  return out;
}

}  // namespace

Result<std::unique_ptr<Gateway>> Gateway::start(const WebOptions& options, const std::string& wwwDir,
                                                GatewaySockets sockets) {
  PAONAV_TRY(validateWebOptions(options));
  std::unique_ptr<Gateway> g(new Gateway(options, std::move(sockets)));
  ServerOptions so;
  so.listen = options.listen;
  so.wwwDir = wwwDir;
  so.allowedHosts = options.allowedHosts;
  Gateway* self = g.get();
  auto server = WebServer::start(so, [self](const std::string& text) { return self->handleRequest(text); });
  if (!server.ok()) return server.error();
  g->server_ = std::move(*server);
  return g;
}

Gateway::~Gateway() {
  server_.reset();
}

std::string Gateway::handleRequest(const std::string& text) {
  ++counters_.commands;
  auto req = parsePageRequest(text);
  if (!req.ok()) {
    ++counters_.commandsRefused;
    const std::string& m = req.error().message;
    const auto colon = m.find(':');
    // The page's id, if it gave one, so it can match the refusal.
    uint64_t id = 0;
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_object() && j.contains("id") && j["id"].is_number_unsigned()) id = j["id"].get<uint64_t>();
    return errorReplyJson(id, "REPLY_CODE_INVALID_ARGUMENT", m,
                          colon == std::string::npos ? "" : m.substr(0, colon));
  }
  v1::Command& cmd = req->command;
  auto* h = cmd.mutable_header();
  h->set_device_id(options_.deviceId);
  h->set_role(v1::DEVICE_ROLE_CLIENT);
  h->set_publish_time_ns(MonotonicClock::instance().now());
  cmd.set_request_id(nextRequestId_++);
  auto requester = Requester::connect(options_.command, sockets_.command);
  if (!requester.ok()) return errorReplyJson(req->id, "GATEWAY_UNAVAILABLE", requester.error().describe());
  auto raw = requester->request(cmd.SerializeAsString(), options_.commandTimeoutMs);
  if (!raw.ok()) {
    ++counters_.commandsUnanswered;
    return errorReplyJson(req->id, "GATEWAY_TIMEOUT",
                          "paonavd did not answer at " + options_.command + " within " +
                              std::to_string(options_.commandTimeoutMs) + " ms: " + raw.error().message);
  }
  v1::CommandReply reply;
  if (auto st = parseMessage(*raw, &reply, kMaxReplyBytes); !st.ok())
    return errorReplyJson(req->id, "GATEWAY_BAD_REPLY",
                          "paonavd's reply is not a CommandReply: " + st.error().message);
  const auto polling = cmd.has_status() ||
                       (cmd.has_calibrate() && cmd.calibrate().action() == v1::CALIBRATION_ACTION_PROGRESS);
  if (polling) {
    PAONAV_LOG(kDebug, "command") << text << " -> " << v1::ReplyCode_Name(reply.code()) << ": "
                                  << reply.message();
  } else {
    PAONAV_LOG(kInfo, "command") << text << " -> " << v1::ReplyCode_Name(reply.code()) << ": "
                                 << reply.message();
  }
  return replyJson(req->id, reply);
}

Status Gateway::run(const std::atomic<bool>* stop) {
  auto navSub = Subscriber::connect({options_.nav}, {"nav", "health"}, sockets_.nav);
  if (!navSub.ok()) return navSub.error();
  std::optional<Subscriber> frameSub;
  if (!options_.frames.empty()) {
    SocketOptions fo = sockets_.frames;
    const SocketOptions video = videoSocketOptions();
    fo.recvHwm = video.recvHwm;
    auto s = Subscriber::connect({options_.frames}, {"frame"}, fo);
    if (!s.ok()) return s.error();
    frameSub.emplace(std::move(*s));
  }
  PAONAV_LOG(kInfo, "web") << "serving " << server_->url() << " (nav " << options_.nav << ", commands "
                           << options_.command << ", frames "
                           << (options_.frames.empty() ? "none" : options_.frames) << ")";

  const Clock& clock = MonotonicClock::instance();
  GrayJpegEncoder encoder;
  const TimeNs imagePeriod = static_cast<TimeNs>(1e9 / options_.imageMaxFps);
  TimeNs lastNav = -1, lastFrame = -1, lastImageSent = -1, lastStatus = -1, navHealed = clock.now(),
         frameHealed = clock.now();
  uint64_t paonavdSession = 0;
  std::optional<std::string> pendingFrame;  // newest frame payload not yet sent
  double pendingRxMs = 0;
  std::string lastEvent;

  while (!(stop && stop->load()) && !stopRequested()) {
    std::vector<zmq::socket_t*> socks{&navSub->socket()};
    if (frameSub) socks.push_back(&frameSub->socket());
    auto ready = pollReadable(socks, 10);
    const TimeNs now = clock.now();
    // Nav: every state is pushed; the page's slot keeps only the newest.
    for (;;) {
      auto r = navSub->receive(0);
      if (!r.ok()) {
        ++counters_.navMalformed;
        continue;
      }
      if (!*r) break;
      const Message& m = **r;
      if (m.topic == "nav") {
        v1::NavState nav;
        if (!parseMessage(m.payload, &nav, kMaxNavBytes).ok()) {
          ++counters_.navMalformed;
          continue;
        }
        ++counters_.nav;
        lastNav = now;
        const uint64_t session = nav.header().session_id();
        if (paonavdSession != 0 && session != paonavdSession) {
          ++counters_.paonavdRestarts;
          lastEvent = "paonavd restarted (new session)";
          PAONAV_LOG(kWarn, "web") << "paonavd restarted (session " << paonavdSession << " -> " << session
                                   << ")";
        }
        paonavdSession = session;
        std::string j =
            "{\"type\":\"nav\",\"gw_rx_ms\":" + std::to_string(wallMs()) + ",\"nav\":" + protoJson(nav) + "}";
        server_->pushNav(std::move(j));
      } else if (m.topic == "health") {
        v1::DeviceHealth h;
        if (!parseMessage(m.payload, &h, kMaxHealthBytes).ok()) {
          ++counters_.navMalformed;
          continue;
        }
        server_->pushText("{\"type\":\"health\",\"health\":" + protoJson(h) + "}");
      }
    }
    // Frames: only the newest is kept; it goes out when the page's rate allows.
    if (frameSub) {
      for (;;) {
        auto r = frameSub->receive(0);
        if (!r.ok()) {
          ++counters_.framesMalformed;
          continue;
        }
        if (!*r) break;
        ++counters_.frames;
        lastFrame = now;
        pendingFrame = std::move((*r)->payload);
        pendingRxMs = wallMs();
      }
      if (pendingFrame && (lastImageSent < 0 || now - lastImageSent >= imagePeriod)) {
        v1::CameraFrame f;
        std::string jpeg;
        Status st = parseMessage(*pendingFrame, &f, kMaxFrameBytes);
        if (st.ok()) {
          if (f.encoding() == v1::PIXEL_ENCODING_JPEG) {
            jpeg = f.data();
          } else if (f.encoding() == v1::PIXEL_ENCODING_GRAY8) {
            st = encoder.encode(reinterpret_cast<const uint8_t*>(f.data().data()), f.data().size(),
                                static_cast<int>(f.width()), static_cast<int>(f.height()),
                                static_cast<int>(f.stride()), options_.jpegQuality, &jpeg);
          } else {
            st = Error(ErrorCode::kInvalidArgument, "unknown pixel encoding");
          }
        }
        if (st.ok()) {
          server_->pushImage(std::make_shared<const std::string>(imageMessage(f, jpeg, pendingRxMs)));
          ++counters_.imagesSent;
          lastImageSent = now;
        } else {
          ++counters_.framesMalformed;
          PAONAV_LOG(kDebug, "web") << "frame not shown: " << st.error().message;
        }
        pendingFrame.reset();
      }
    }
    // A publisher that restarted after a protocol error is only found again
    // by re-connecting (Subscriber::reconnect).
    if ((lastNav < 0 || now - lastNav > kHealAfter) && now - navHealed > kHealAfter) {
      (void)navSub->reconnect();
      navHealed = now;
    }
    if (frameSub && (lastFrame < 0 || now - lastFrame > kHealAfter) && now - frameHealed > kHealAfter) {
      (void)frameSub->reconnect();
      frameHealed = now;
    }
    if (lastStatus < 0 || now - lastStatus >= kStatusPeriod) {
      nlohmann::json s;
      s["type"] = "gateway";
      s["gw_ms"] = wallMs();
      s["nav_connected"] = lastNav >= 0 && nsToMs(now - lastNav) <= options_.navSilentMs;
      s["nav_age_ms"] = lastNav < 0 ? -1.0 : nsToMs(now - lastNav);
      s["frames_age_ms"] = lastFrame < 0 ? -1.0 : nsToMs(now - lastFrame);
      s["camera"] = !options_.frames.empty();
      s["nav_silent_ms"] = options_.navSilentMs;
      s["paonavd_session"] = std::to_string(paonavdSession);
      s["paonavd_restarts"] = counters_.paonavdRestarts.load();
      s["nav_endpoint"] = options_.nav;
      s["command_endpoint"] = options_.command;
      s["event"] = lastEvent;
      s["version"] = PAONAV_VERSION;
      server_->pushText(s.dump());
      lastStatus = now;
    }
    (void)ready;
  }
  return okStatus();
}

}  // namespace paonav::web
