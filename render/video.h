// MP4 output: frames to H.264 (libx264 through libavcodec, yuv420p, BT.709), the song's audio to
// AAC, muxed by libavformat with faststart, or in fragments for a long video. Both streams start
// at 0. Written to a temporary file beside the target and renamed when complete; destroyed
// unfinished, it removes the temporary.
#pragma once
#include <memory>
#include <string>

#include "host/io/audio.h"
#include "host/util/params.h"

namespace dg {

struct VideoOptions {
  int width = 1280, height = 720;
  double fps = 30;
  int crf = 20;
  std::string preset = "veryfast";
  int audio_bitrate = 160000;
  // Fragmented MP4: a moof and its samples per GOP (2 s), so the muxer holds one GOP's index, not
  // every packet's until the trailer (about 230 B of memory a frame with faststart, 75 MB for
  // three hours). Edit lists start both streams at 0 as faststart's do; a browser trims the AAC
  // priming as it does there. Set by the dance for a video past its hold bound.
  bool fragmented = false;
  static const std::vector<ParamDecl<VideoOptions>>& params();
};

class VideoWriter {
 public:
  // `audio` (nullptr: no audio stream) is read as the frames come, a few AAC frames ahead of the
  // video, so the song is never held; it must outlive the writer. Throws dg::Error(Output).
  VideoWriter(const std::string& path, const VideoOptions& options, AudioSource* audio);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void add_frame(const unsigned char* rgb);  // width*height*3 bytes
  void finish();                              // flush, trailer, rename into place
  int64_t frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dg
