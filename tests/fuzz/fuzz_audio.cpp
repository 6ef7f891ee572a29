// libFuzzer target: the audio decoding entry point (libavformat/libavcodec/libswresample) on
// arbitrary bytes written to a file, then the music analysis of whatever decodes.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "compute/backend.h"
#include "compute/error.h"
#include "host/io/audio.h"
#include "host/music/analysis.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/dancegraph-fuzz-audio-" + std::to_string(::getpid());
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    dg::Audio a = dg::decode_audio(path, 22050, 1);
    if (a.samples.size() > 22050 * 3 && a.samples.size() < 22050 * 8) {  // short decodes keep executions fast
      static auto cpu = dg::compute::make_cpu_backend();
      (void)dg::analyze_music(a.samples, dg::MusicParams{}, *cpu, path);
    }
  } catch (const dg::Error&) {
  }
  return 0;
}
