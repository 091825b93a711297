#include "paonav/daemon/frame_content.h"

#include <cstdint>

namespace paonav::daemon {

Status checkFrameHeader(const v1::CameraFrame& f, const JpegDecoder& jpeg) {
  if (f.encoding() == v1::PIXEL_ENCODING_JPEG) {
    auto size = jpeg.inspect(f.data());
    if (!size.ok()) return Error(ErrorCode::kCorrupt, "JPEG refused before decoding: " + size.error().message);
    if (size->width != static_cast<int>(f.width()) || size->height != static_cast<int>(f.height()))
      return Error(ErrorCode::kCorrupt, "JPEG size disagrees with the frame header");
    return okStatus();
  }
  const uint64_t need = static_cast<uint64_t>(f.stride()) * f.height();
  if (f.encoding() != v1::PIXEL_ENCODING_GRAY8 || f.width() == 0 || f.height() == 0 ||
      f.stride() < f.width() || f.data().size() != need)
    return Error(ErrorCode::kCorrupt, "frame content disagrees with its header");
  return okStatus();
}

Result<host::GrayImageView> frameImage(const v1::CameraFrame& f, JpegDecoder* jpeg, GrayImage* buffer) {
  if (f.encoding() != v1::PIXEL_ENCODING_JPEG) {
    return host::GrayImageView{reinterpret_cast<const uint8_t*>(f.data().data()), static_cast<int>(f.width()),
                               static_cast<int>(f.height()), static_cast<int>(f.stride())};
  }
  if (auto st = jpeg->decode(f.data(), buffer); !st.ok()) return st.error().wrap("undecodable JPEG");
  if (buffer->width != static_cast<int>(f.width()) || buffer->height != static_cast<int>(f.height()))
    return Error(ErrorCode::kCorrupt, "JPEG size disagrees with the frame header");
  return host::GrayImageView{buffer->pixels.data(), buffer->width, buffer->height, buffer->stride};
}

}  // namespace paonav::daemon
