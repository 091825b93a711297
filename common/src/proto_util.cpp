#include "paonav/common/proto_util.h"

#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <random>

namespace paonav {

void toProto(const Quat& q, v1::Quaternion* out) {
  out->set_w(q.w());
  out->set_x(q.x());
  out->set_y(q.y());
  out->set_z(q.z());
}

void toProto(const Vec3& v, v1::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Result<Quat> fromProto(const v1::Quaternion& q, double tol) { return quatFromWxyz(q.w(), q.x(), q.y(), q.z(), tol); }

Result<Vec3> fromProto(const v1::Vector3& v) {
  Vec3 out(v.x(), v.y(), v.z());
  if (!out.allFinite()) return Error(ErrorCode::kInvalidArgument, "vector has a non-finite component");
  return out;
}

HeaderStamper::HeaderStamper(std::string deviceId, v1::DeviceRole role, uint64_t sessionId)
    : deviceId_(std::move(deviceId)), role_(role), sessionId_(sessionId) {}

void HeaderStamper::stamp(v1::Header* h, TimeNs captureTimeNs, const Clock& clock) {
  h->set_device_id(deviceId_);
  h->set_role(role_);
  h->set_session_id(sessionId_);
  h->set_sequence(sequence_++);
  h->set_capture_time_ns(captureTimeNs);
  h->set_publish_time_ns(clock.now());
}

uint64_t newSessionId() {
  std::random_device rd;
  return (static_cast<uint64_t>(rd()) << 32) ^ rd() ^ static_cast<uint64_t>(MonotonicClock::instance().now());
}

Status parseMessage(std::string_view bytes, google::protobuf::Message* out, size_t maxBytes) {
  if (bytes.size() > maxBytes)
    return Error(ErrorCode::kOutOfRange, out->GetTypeName() + " of " + std::to_string(bytes.size()) +
                                             " bytes exceeds the limit of " + std::to_string(maxBytes));
  if (!out->ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Error(ErrorCode::kCorrupt, "cannot parse " + out->GetTypeName());
  return okStatus();
}

Result<std::string> toJson(const google::protobuf::Message& m, bool pretty) {
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = pretty;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  std::string out;
  auto st = google::protobuf::util::MessageToJsonString(m, &out, o);
  if (!st.ok()) return Error(ErrorCode::kInternal, "json: " + std::string(st.message()));
  return out;
}

Status fromJson(std::string_view json, google::protobuf::Message* out) {
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = false;
  auto st = google::protobuf::util::JsonStringToMessage(std::string(json), out, o);
  if (!st.ok()) return Error(ErrorCode::kCorrupt, "json: " + std::string(st.message()));
  return okStatus();
}

}  // namespace paonav
