#pragma once
// A client of paonavd's OpenIGTLink server built from OpenIGTLink's own
// classes (as 3D Slicer's OpenIGTLinkIF is): what the tests read the server with.

#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlStatusMessage.h>
#include <igtlTransformMessage.h>

#include <optional>
#include <string>

namespace paonav::daemon::test {

struct Received {
  std::string type, device;
  igtl::Matrix4x4 matrix{};
  int code = 0;
  std::string errorName, text;
  int64_t subCode = 0;
};

class IgtlClient {
 public:
  explicit IgtlClient(int port) : socket_(igtl::ClientSocket::New()) {
    connected_ = socket_->ConnectToServer("127.0.0.1", port) == 0;
    socket_->SetReceiveTimeout(3000);
  }
  ~IgtlClient() { socket_->CloseSocket(); }
  bool connected() const { return connected_; }

  // The next message, decoded; nullopt on timeout or a bad CRC.
  std::optional<Received> next() {
    auto header = igtl::MessageHeader::New();
    header->InitPack();
    if (socket_->Receive(header->GetPackPointer(), header->GetPackSize()) != header->GetPackSize()) return std::nullopt;
    header->Unpack();
    Received r;
    r.type = header->GetDeviceType();
    r.device = header->GetDeviceName();
    if (r.type == "TRANSFORM") {
      auto t = igtl::TransformMessage::New();
      t->SetMessageHeader(header);
      t->AllocatePack();
      if (socket_->Receive(t->GetPackBodyPointer(), t->GetPackBodySize()) != t->GetPackBodySize()) return std::nullopt;
      if (!(t->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) return std::nullopt;
      t->GetMatrix(r.matrix);
    } else if (r.type == "STATUS") {
      auto s = igtl::StatusMessage::New();
      s->SetMessageHeader(header);
      s->AllocatePack();
      if (socket_->Receive(s->GetPackBodyPointer(), s->GetPackBodySize()) != s->GetPackBodySize()) return std::nullopt;
      if (!(s->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) return std::nullopt;
      r.code = s->GetCode();
      r.subCode = s->GetSubCode();
      r.errorName = s->GetErrorName();
      r.text = s->GetStatusString();
    } else {
      socket_->Skip(header->GetBodySizeToRead(), 0);
    }
    return r;
  }

  // Reads until a message of `device` arrives (or `limit` messages pass).
  std::optional<Received> until(const std::string& device, int limit = 500) {
    for (int i = 0; i < limit; ++i) {
      auto r = next();
      if (!r) return std::nullopt;
      if (r->device == device) return r;
    }
    return std::nullopt;
  }

 private:
  igtl::ClientSocket::Pointer socket_;
  bool connected_ = false;
};

}  // namespace paonav::daemon::test
