// libFuzzer target: the audio decoding entry points (libavformat/libavcodec/libswresample) on
// arbitrary bytes written to a file: decode_audio, and the two-sink block decode of `beats`. The music analysis is not run here: under ASan and coverage
// it costs about a second per decodable input and held the target to ~1 execution per second;
// its odd inputs (silence, too short, non-finite samples) are covered by the bad-input tests.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "host/util/error.h"
#include "host/io/audio.h"

namespace {
// The file each input is written to, one per fuzzing process, removed when it exits.
struct InputFile {
  const std::string path = "/tmp/dancegraph-fuzz-audio-" + std::to_string(::getpid());
  ~InputFile() { std::remove(path.c_str()); }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const InputFile input;
  const std::string& path = input.path;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    dg::Audio a = dg::decode_audio(path, 22050, 1);
    // The decoder's contract: bounded finite samples, mono, at the requested rate.
    for (float v : a.samples)
      if (!(v >= -dg::kMaxSampleMagnitude && v <= dg::kMaxSampleMagnitude)) __builtin_trap();
    if (a.sample_rate != 22050 || a.channels != 1 || a.samples.empty()) __builtin_trap();
    // The first pass of `beats`: one decode into two sinks, the source's own rate and layout (for
    // the loudness meter) and the analysis signal, which must equal what decode_audio gave.
    std::vector<dg::AudioSink> sinks(2);
    size_t native_frames = 0, mono_frames = 0;
    sinks[0].take = [&](const float* x, size_t frames) {
      for (size_t i = 0; i < frames * sinks[0].layout_channels; ++i)
        if (!(x[i] >= -dg::kMaxSampleMagnitude && x[i] <= dg::kMaxSampleMagnitude)) __builtin_trap();
      native_frames += frames;
    };
    sinks[1].sample_rate = 22050;
    sinks[1].channels = 1;
    sinks[1].take = [&](const float* x, size_t frames) {
      for (size_t i = 0; i < frames; ++i)
        if (mono_frames + i >= a.samples.size() || x[i] != a.samples[mono_frames + i]) __builtin_trap();
      mono_frames += frames;
    };
    dg::decode_audio_blocks(path, sinks);
    if (mono_frames != a.samples.size() || native_frames == 0 || sinks[0].layout_channels < 1 || sinks[0].layout_channels > 2)
      __builtin_trap();
  } catch (const dg::Error&) {
  }
  return 0;
}
