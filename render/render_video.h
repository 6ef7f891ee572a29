// Renders a dance and encodes it in a pipeline: a render thread (itself parallel over tiles)
// fills a small ring of frames while the caller's thread converts and encodes them, so both
// cores work. Frames can also (or instead) be written as PNG files.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "host/io/audio.h"
#include "render/rasterizer.h"
#include "render/video.h"

namespace dg {

struct RenderJob {
  std::string mp4;         // "" = no video
  std::string frames_dir;  // "" = no PNG frames
  RenderOptions render;
  VideoOptions video;
  AudioSource* audio = nullptr;  // the video's audio track (nullptr: none)
  std::function<void(int64_t done, int64_t total)> progress;
};

struct RenderStats {
  double seconds = 0, render_seconds = 0;
  int64_t frames = 0;
};

// `frames`: the dance as world joint positions, one pose per video frame.
RenderStats render_dance(const PoseView& frames, const RenderJob& job);

}  // namespace dg
