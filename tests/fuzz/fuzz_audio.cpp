// libFuzzer target: the audio decoding entry point (libavformat/libavcodec/libswresample) on
// arbitrary bytes written to a file. The music analysis is not run here: under ASan and coverage
// it costs about a second per decodable input and held the target to ~1 execution per second;
// its odd inputs (silence, too short, non-finite samples) are covered by the bad-input tests.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "host/util/error.h"
#include "host/io/audio.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/dancegraph-fuzz-audio-" + std::to_string(::getpid());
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
  } catch (const dg::Error&) {
  }
  return 0;
}
