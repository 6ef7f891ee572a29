// What the FFmpeg readers in host/io share: error codes as text, for messages, and ownership of
// an AVFrame.
#pragma once
extern "C" {
#include <libavutil/error.h>
#include <libavutil/frame.h>
}
#include <string>

namespace dg {
struct FrameCloser {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};

inline std::string av_error_text(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof buf);
  return buf;
}
}  // namespace dg
