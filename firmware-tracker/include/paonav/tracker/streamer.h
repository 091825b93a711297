#pragma once
// The tracker's network side: the PUB socket that streams frames (topic
// "frame", paonav.v1.CameraFrame) and health (topic "health",
// paonav.v1.DeviceHealth), with the video socket options so that a slow
// receiver drops old frames instead of queueing latency.

#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/link_security.h"
#include "paonav/common/transport.h"
#include "paonav/tracker/encoder.h"
#include "paonav/tracker/frame_source.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/health.pb.h"

namespace paonav::tracker {

inline constexpr const char* kFrameTopic = "frame";
inline constexpr const char* kHealthTopic = "health";

class FrameStreamer {
 public:
  static Result<FrameStreamer> bind(const std::string& endpoint, const std::string& deviceId, uint64_t sessionId,
                                    const Clock& clock, const LinkSecurity& security = LinkSecurity::plaintext());

  // Publishes one encoded frame; `data` is moved into the message.
  // readyTimeNs: when the source handed the frame over (CLOCK_MONOTONIC ns).
  // Returns the error of a failed send (a frame the high-water mark refuses
  // is dropped and counted, not an error).
  Status publishFrame(const Frame& frame, TimeNs readyTimeNs, Encoding encoding, int jpegQuality, std::string&& data,
                      uint32_t encodeTimeUs);
  // Stamps the header (its own sequence) and publishes.
  Status publishHealth(v1::DeviceHealth* health);

  const std::string& endpoint() const { return publisher_.endpoint(); }
  uint64_t published() const { return publisher_.published(); }
  uint64_t droppedBySocket() const { return publisher_.dropped(); }
  uint64_t framesPublished() const { return framesPublished_; }

 private:
  FrameStreamer(Publisher p, const std::string& deviceId, uint64_t sessionId, const Clock& clock)
      : publisher_(std::move(p)),
        frameStamper_(deviceId, v1::DEVICE_ROLE_TRACKER, sessionId),
        healthStamper_(deviceId, v1::DEVICE_ROLE_TRACKER, sessionId),
        clock_(&clock) {}

  Publisher publisher_;
  HeaderStamper frameStamper_;
  HeaderStamper healthStamper_;
  const Clock* clock_;
  v1::CameraFrame message_;  // reused: keeps its allocations between frames
  std::string wire_;
  uint64_t framesPublished_ = 0;
};

}  // namespace paonav::tracker
