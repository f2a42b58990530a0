// FFmpeg's text for one of its error codes, for the messages of the decoder and the encoder.
#pragma once

#include <string>

extern "C" {
#include <libavutil/error.h>
}

namespace suhmo::media {

inline std::string av_error(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

}  // namespace suhmo::media
