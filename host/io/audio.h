// Audio decoding through FFmpeg's libraries: any container and codec they read, any rate and
// channel count, resampled (libswresample) to float PCM at the requested rate.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace dg {

// Decoded samples are finite and within +-kMaxSampleMagnitude (1.0 is full scale).
inline constexpr float kMaxSampleMagnitude = 64.0f;

struct Audio {
  std::vector<float> samples;  // interleaved, `channels` per frame
  int sample_rate = 0;
  int channels = 0;
  std::vector<std::string> warnings;  // e.g. where a corrupt stream stopped decoding
  double duration() const { return sample_rate ? double(samples.size()) / channels / sample_rate : 0.0; }
};

// channels = 1 downmixes to mono; channels = 0 keeps the source layout (at most 2: stereo).
// sample_rate = 0 keeps the source rate. Throws dg::Error(Input) naming the file and, for a
// stream that breaks before anything decodes, the time.
Audio decode_audio(const std::string& path, int sample_rate, int channels);

// Opens the file's container and its best audio stream's decoder, decoding nothing: a quick
// check that fails, like decode_audio, on a file that is not readable audio.
void probe_audio(const std::string& path);

// One pass over a file's audio stream, delivering its samples block by block to every sink at the
// sink's rate and channels (0: the source's rate; 0 channels: its layout, at most 2; 1: mono), so
// that a long song need not be held. Each block is interleaved float, finite and within
// +-kMaxSampleMagnitude. Returns the warnings (where a corrupt stream stopped); throws like
// decode_audio.
struct AudioSink {
  int sample_rate = 0;
  int channels = 0;
  std::function<void(const float* interleaved, size_t frames)> take;
  int rate = 0, layout_channels = 0;  // what the blocks carry, set before the first block
};
std::vector<std::string> decode_audio_blocks(const std::string& path, std::vector<AudioSink>& sinks);

// Audio pulled block by block, for a consumer that sets the pace (the video muxer takes the
// song's audio as the frames are encoded, so a three-hour song is never held).
class AudioSource {
 public:
  virtual ~AudioSource() = default;
  virtual int sample_rate() const = 0;
  virtual int channels() const = 0;
  // Up to `frames` frames, interleaved, into `dst`; returns how many (fewer only at the end).
  virtual size_t read(float* dst, size_t frames) = 0;
};

// A file's audio stream, decoded as it is read (the same decoder, checks and resampling as
// decode_audio_blocks). The constructor opens the stream and throws like decode_audio.
class AudioFileReader final : public AudioSource {
 public:
  AudioFileReader(const std::string& path, int sample_rate, int channels);
  ~AudioFileReader() override;
  int sample_rate() const override;
  int channels() const override;
  size_t read(float* dst, size_t frames) override;
  const std::vector<std::string>& warnings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Decoded audio held in memory (tests, short synthesised songs).
class AudioBufferReader final : public AudioSource {
 public:
  explicit AudioBufferReader(const Audio& audio) : audio_(audio) {}
  int sample_rate() const override { return audio_.sample_rate; }
  int channels() const override { return audio_.channels; }
  size_t read(float* dst, size_t frames) override;

 private:
  const Audio& audio_;
  size_t pos_ = 0;  // frames read
};

// Writes 16-bit PCM WAV (used for the demo song and tests). Throws dg::Error(Output).
void write_wav(const std::string& path, const std::vector<float>& interleaved, int sample_rate, int channels);

}  // namespace dg
