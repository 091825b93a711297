#pragma once
// Conversions between the wire messages (paonav.v1) and the Eigen types the
// algorithms use, with validation on the way in, and header stamping.

#include <string>

#include "paonav/common/clock.h"
#include "paonav/common/result.h"
#include "paonav/common/rotation.h"
#include "paonav/v1/header.pb.h"
#include "paonav/v1/imu.pb.h"

namespace google::protobuf {
class Message;
}

namespace paonav {

void toProto(const Quat& q, v1::Quaternion* out);
void toProto(const Vec3& v, v1::Vector3* out);
// Rejects non-finite or non-unit (|norm - 1| > tol) quaternions.
Result<Quat> fromProto(const v1::Quaternion& q, double tol = 1e-2);
Result<Vec3> fromProto(const v1::Vector3& v);

// Produces headers for one device and topic: sequence +1 per call.
class HeaderStamper {
 public:
  HeaderStamper(std::string deviceId, v1::DeviceRole role, uint64_t sessionId);
  // Fills device id, role, session, the next sequence, the capture time and
  // publish time = clock now.
  void stamp(v1::Header* header, TimeNs captureTimeNs, const Clock& clock);
  uint64_t nextSequence() const { return sequence_; }

 private:
  std::string deviceId_;
  v1::DeviceRole role_;
  uint64_t sessionId_;
  uint64_t sequence_ = 0;
};

// A random per-process session id (see Header.session_id).
uint64_t newSessionId();

// Parses a message and checks it is not larger than maxBytes.
Status parseMessage(std::string_view bytes, google::protobuf::Message* out, size_t maxBytes);

// Protobuf JSON (field names as in the .proto), for state files and --json.
Result<std::string> toJson(const google::protobuf::Message& m, bool pretty = true);
Status fromJson(std::string_view json, google::protobuf::Message* out);

}  // namespace paonav
