// FFmpeg error codes as text, for messages.
#pragma once
extern "C" {
#include <libavutil/error.h>
}
#include <string>

namespace dg {
inline std::string av_error_text(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof buf);
  return buf;
}
}  // namespace dg
