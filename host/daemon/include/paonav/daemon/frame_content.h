#pragma once
// What paonavd checks in a CameraFrame's content (DESIGN §7), apart from the
// link's identity, sequence and time window (DeviceLink::admit). Pure
// functions of the message, so the daemon's loop, the tests and the fuzzer
// run the same checks:
//   before admission: a frame's header must describe its data (a frame that
//     lies about itself must not move the link's sequence or liveness): a
//     GRAY8 frame's size its data's, a JPEG's own headers (read, not decoded)
//     the frame header's size and a kind that decodes in one pass;
//   after it: a JPEG must decode, to the size its header says.
// Each error's message is the reason the tracker link records.

#include "paonav/common/result.h"
#include "paonav/daemon/jpeg_decoder.h"
#include "paonav/host/pipeline.h"
#include "paonav/v1/frame.pb.h"

namespace paonav::daemon {

// GRAY8: width, height > 0, stride >= width, data of stride * height bytes.
// JPEG: JpegDecoder::inspect accepts it and its size is the header's (so the
// camera-size check that follows holds before anything is decoded). Any
// other encoding is refused.
Status checkFrameHeader(const v1::CameraFrame& frame, const JpegDecoder& jpeg);

// The frame's pixels: a view of the GRAY8 data inside `frame`, or the JPEG
// decoded into *buffer (reused from frame to frame). Either view lives as
// long as `frame` and *buffer. Call after checkFrameHeader.
Result<host::GrayImageView> frameImage(const v1::CameraFrame& frame, JpegDecoder* jpeg, GrayImage* buffer);

}  // namespace paonav::daemon
