#include "paonav/tracker/streamer.h"

namespace paonav::tracker {

Result<FrameStreamer> FrameStreamer::bind(const std::string& endpoint, const std::string& deviceId,
                                          uint64_t sessionId, const Clock& clock, const LinkSecurity& security) {
  PAONAV_ASSIGN_OR_RETURN(SocketOptions o, security.server(videoSocketOptions(), "data", {KeyRole::kHost}));
  PAONAV_ASSIGN_OR_RETURN(Publisher p, Publisher::bind(endpoint, o));
  return FrameStreamer(std::move(p), deviceId, sessionId, clock);
}

Status FrameStreamer::publishFrame(const Frame& frame, TimeNs readyTimeNs, Encoding encoding, int jpegQuality,
                                   std::string&& data, uint32_t encodeTimeUs) {
  v1::CameraFrame& m = message_;
  m.set_width(static_cast<uint32_t>(frame.width));
  m.set_height(static_cast<uint32_t>(frame.height));
  // Raw frames go packed (encodeRaw), so the wire stride is the width.
  m.set_stride(static_cast<uint32_t>(frame.width));
  m.set_encoding(encoding == Encoding::kJpeg ? v1::PIXEL_ENCODING_JPEG : v1::PIXEL_ENCODING_GRAY8);
  m.mutable_data()->swap(data);
  m.set_exposure_us(frame.exposureUs);
  m.set_analogue_gain(frame.analogueGain);
  m.set_digital_gain(frame.digitalGain);
  m.set_frame_duration_us(frame.frameDurationUs);
  m.set_row_time_ns(frame.rowTimeNs);
  m.set_capture_row(static_cast<float>(frame.captureRow));
  m.set_jpeg_quality(encoding == Encoding::kJpeg ? static_cast<uint32_t>(jpegQuality) : 0);
  m.set_encode_time_us(encodeTimeUs);
  m.set_ready_time_ns(readyTimeNs);
  frameStamper_.stamp(m.mutable_header(), frame.captureTimeNs, *clock_);
  wire_.clear();
  if (!m.SerializeToString(&wire_)) return Error(ErrorCode::kInternal, "cannot serialize CameraFrame");
  // Hand the pixel buffer back so the next frame reuses its capacity.
  m.mutable_data()->swap(data);
  const uint64_t before = publisher_.dropped();
  PAONAV_TRY(publisher_.publish(kFrameTopic, wire_));
  if (publisher_.dropped() == before) ++framesPublished_;
  return okStatus();
}

Status FrameStreamer::publishHealth(v1::DeviceHealth* health) {
  healthStamper_.stamp(health->mutable_header(), clock_->now(), *clock_);
  return publisher_.publish(kHealthTopic, *health);
}

}  // namespace paonav::tracker
