#include "host/io/audio.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
}

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>

#include "host/util/error.h"
#include "host/io/av_error.h"
#include "host/util/atomic_file.h"
#include "host/util/interrupt.h"

namespace dg {
namespace {

struct FormatCloser {
  void operator()(AVFormatContext* f) const { avformat_close_input(&f); }
};
struct CodecCloser {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct SwrCloser {
  void operator()(SwrContext* s) const { swr_free(&s); }
};
struct PacketCloser {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};

// A header can declare anything: refuse implausible rates and channel counts before FFmpeg
// sizes its probe buffers by them (a 109-byte WAV claiming 268 MHz took 25 s and 2 GB), and
// rates too low for music (a 479-byte WAV at 1 Hz resampled to 24 minutes of garbage in 17 s).
void check_plausible(const std::string& path, const AVCodecParameters* cp) {
  if (cp->codec_type != AVMEDIA_TYPE_AUDIO) return;
  const bool rate_known = cp->sample_rate != 0;  // some containers only learn it from the codec
  if (cp->sample_rate > 768000 || cp->sample_rate < 0 || (rate_known && cp->sample_rate < 1000) ||
      cp->ch_layout.nb_channels > 64)
    throw input_error(path + ": implausible audio stream (" + std::to_string(cp->sample_rate) + " Hz, " +
                      std::to_string(cp->ch_layout.nb_channels) + " channels)");
}

std::unique_ptr<AVFormatContext, FormatCloser> open_container(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw input_error(path + ": no such file");
  if (fs::is_directory(path, ec)) throw input_error(path + ": is a directory, not an audio file");
  av_log_set_level(AV_LOG_FATAL);
  AVFormatContext* raw = nullptr;
  int err = avformat_open_input(&raw, path.c_str(), nullptr, nullptr);
  if (err < 0) throw input_error(path + ": not a readable audio file (" + av_error_text(err) + ")");
  std::unique_ptr<AVFormatContext, FormatCloser> fmt(raw);
  for (unsigned i = 0; i < fmt->nb_streams; ++i) check_plausible(path, fmt->streams[i]->codecpar);
  fmt->probesize = 8 << 20;
  fmt->max_analyze_duration = 10 * AV_TIME_BASE;
  if ((err = avformat_find_stream_info(fmt.get(), nullptr)) < 0)
    throw input_error(path + ": cannot read stream information (" + av_error_text(err) + ")");
  return fmt;
}

// The decoder of the best audio stream; `stream` receives its index.
std::unique_ptr<AVCodecContext, CodecCloser> open_decoder(const std::string& path, AVFormatContext* fmt, int& stream) {
  const AVCodec* codec = nullptr;
  stream = av_find_best_stream(fmt, AVMEDIA_TYPE_AUDIO, -1, -1, &codec, 0);
  if (stream < 0 || !codec) throw input_error(path + ": contains no decodable audio stream");
  AVStream* st = fmt->streams[stream];
  check_plausible(path, st->codecpar);
  std::unique_ptr<AVCodecContext, CodecCloser> dec(avcodec_alloc_context3(codec));
  if (!dec) throw std::bad_alloc();
  avcodec_parameters_to_context(dec.get(), st->codecpar);
  if (const int err = avcodec_open2(dec.get(), codec, nullptr); err < 0)
    throw input_error(path + ": cannot open the " + codec->name + " decoder (" + av_error_text(err) + ")");
  if (dec->sample_rate <= 0 || dec->ch_layout.nb_channels <= 0)
    throw input_error(path + ": audio stream has no sample rate or channels");
  if (dec->sample_rate < 1000)
    throw input_error(path + ": implausible audio stream (" + std::to_string(dec->sample_rate) + " Hz)");
  return dec;
}

// Decoded frames to interleaved float at the output rate and channels, handed to a sink chunk by
// chunk (non-finite samples as silence, magnitudes bounded). The resampler is set up for the
// stream's declared format, rate and channels, and again whenever a decoded frame differs from
// them: a stream may change mid-way (a fuzzed MPEG-1 file switched layouts, and swr read a channel
// plane the frame did not have).
class Resampler {
 public:
  using Sink = std::function<void(const float*, size_t)>;
  Resampler(const std::string& path, int rate, int channels, Sink sink, std::vector<std::string>& warnings)
      : path_(path), rate_out_(rate), channels_out_(channels), sink_(std::move(sink)), warnings_(warnings) {
    av_channel_layout_default(&out_layout_, channels);
  }
  void setup(int format, int rate, const AVChannelLayout& layout) {
    // Zeroed first: av_channel_layout_copy() uninitialises its destination, and stack garbage
    // there was freed as a custom channel map (a double free, once in a while, on a fuzz finding).
    AVChannelLayout in_layout{};
    if (layout.order == AV_CHANNEL_ORDER_UNSPEC) av_channel_layout_default(&in_layout, layout.nb_channels);
    else av_channel_layout_copy(&in_layout, &layout);
    SwrContext* raw = nullptr;
    const int e = swr_alloc_set_opts2(&raw, &out_layout_, AV_SAMPLE_FMT_FLT, rate_out_, &in_layout,
                                      static_cast<AVSampleFormat>(format), rate, 0, nullptr);
    av_channel_layout_uninit(&in_layout);
    swr_.reset(raw);
    if (e < 0 || swr_init(swr_.get()) < 0) throw input_error(path_ + ": cannot convert this audio format");
    format_ = format, rate_ = rate, channels_ = layout.nb_channels;
  }
  // Converts a frame (nullptr: flush). A frame in another format resets the resampler, or is
  // skipped with a warning when implausible; returns false then.
  bool convert(const AVFrame* f, double at_seconds) {
    if (f && (f->format != format_ || f->sample_rate != rate_ || f->ch_layout.nb_channels != channels_)) {
      if (f->sample_rate < 1000 || f->sample_rate > 768000 || f->ch_layout.nb_channels < 1 ||
          f->ch_layout.nb_channels > 64 || f->format < 0) {
        if (!warned_) warnings_.push_back(path_ + ": implausible audio frame at " + std::to_string(at_seconds) + " s; skipped");
        warned_ = true;
        return false;
      }
      resample(nullptr);  // flush what the old resampler holds
      setup(f->format, f->sample_rate, f->ch_layout);
    }
    resample(f);
    return true;
  }
  size_t frames_out() const { return frames_out_; }

 private:
  // swr writes into a reused scratch buffer (sized for the largest frame seen), and only what it
  // produced goes to the sink.
  void resample(const AVFrame* f) {
    const int in_n = f ? f->nb_samples : 0;
    const int max_out = swr_get_out_samples(swr_.get(), in_n);
    if (max_out <= 0) return;
    const size_t bound = static_cast<size_t>(max_out) * channels_out_;
    if (chunk_.size() < bound) chunk_.resize(bound);
    uint8_t* dst = reinterpret_cast<uint8_t*>(chunk_.data());
    const int got = swr_convert(swr_.get(), &dst, max_out, f ? const_cast<const uint8_t**>(f->extended_data) : nullptr, in_n);
    if (got <= 0) return;
    // Float streams may carry anything: non-finite samples become silence, and magnitudes are
    // bounded (36 dB above full scale) so that the power spectrogram cannot overflow float.
    const size_t n = static_cast<size_t>(got) * channels_out_;
    for (size_t i = 0; i < n; ++i)
      chunk_[i] = std::isfinite(chunk_[i]) ? std::clamp(chunk_[i], -kMaxSampleMagnitude, kMaxSampleMagnitude) : 0.0f;
    sink_(chunk_.data(), static_cast<size_t>(got));
    frames_out_ += static_cast<size_t>(got);
  }
  const std::string& path_;
  int rate_out_, channels_out_;
  Sink sink_;
  std::vector<std::string>& warnings_;
  AVChannelLayout out_layout_{};
  std::unique_ptr<SwrContext, SwrCloser> swr_;
  int format_ = -1, rate_ = 0, channels_ = 0;
  bool warned_ = false;
  size_t frames_out_ = 0;
  std::vector<float> chunk_;
};

// Reads every packet of the stream through the decoder and the resampler. Damage past the start
// is a warning (the audio decoded so far is kept), never silent garbage.
class DecodeLoop {
 public:
  DecodeLoop(const std::string& path, AVFormatContext* fmt, AVCodecContext* dec, int stream,
             std::vector<std::unique_ptr<Resampler>>& resamplers, std::vector<std::string>& warnings)
      : path_(path), fmt_(fmt), dec_(dec), stream_(stream), rs_(resamplers), warnings_(warnings) {}
  bool run() {
    while (step()) {
    }
    return broken_;
  }
  // One packet through; at the end, the decoder and the resamplers are flushed and it returns
  // false (so a reader can pull the stream a packet at a time).
  bool step() {
    if (done_) return false;
    if (read_packet()) return true;
    avcodec_send_packet(dec_, nullptr);
    drain();
    for (auto& r : rs_) r->convert(nullptr, seconds_);  // flush the resamplers
    done_ = true;
    return false;
  }
  bool broken() const { return broken_; }

 private:
  void warn(const std::string& what) {
    warnings_.push_back(Location{path_, 0, seconds_}.str() + ": " + what);
    broken_ = true;
  }
  bool read_packet() {
    throw_if_interrupted();
    const int err = av_read_frame(fmt_, pkt_.get());
    if (err == AVERROR_EOF) return false;
    if (err < 0) {
      warn("reading stopped (" + av_error_text(err) + "); using the audio decoded so far");
      return false;
    }
    if (pkt_->stream_index == stream_) {
      const int s = avcodec_send_packet(dec_, pkt_.get());
      if (s < 0 && s != AVERROR(EAGAIN) && !broken_) warn("corrupt data (" + av_error_text(s) + "); skipped");
      if (s < 0 && s != AVERROR(EAGAIN)) broken_ = true;
      if (!drain()) warn("decoding failed");
    }
    av_packet_unref(pkt_.get());
    return true;
  }
  bool drain() {
    while (true) {
      const int r = avcodec_receive_frame(dec_, frame_.get());
      if (r == AVERROR(EAGAIN) || r == AVERROR_EOF) return true;
      if (r < 0) return false;
      for (auto& resampler : rs_)
        if (!resampler->convert(frame_.get(), seconds_)) broken_ = true;
      seconds_ += double(frame_->nb_samples) / dec_->sample_rate;
      av_frame_unref(frame_.get());
    }
  }
  const std::string& path_;
  AVFormatContext* fmt_;
  AVCodecContext* dec_;
  int stream_;
  std::vector<std::unique_ptr<Resampler>>& rs_;
  std::vector<std::string>& warnings_;
  std::unique_ptr<AVFrame, FrameCloser> frame_{av_frame_alloc()};
  std::unique_ptr<AVPacket, PacketCloser> pkt_{av_packet_alloc()};
  double seconds_ = 0;
  bool broken_ = false, done_ = false;
};

}  // namespace

std::vector<std::string> decode_audio_blocks(const std::string& path, std::vector<AudioSink>& sinks) {
  auto fmt = open_container(path);
  int stream = -1;
  auto dec = open_decoder(path, fmt.get(), stream);
  std::vector<std::string> warnings;
  std::vector<std::unique_ptr<Resampler>> resamplers;
  for (AudioSink& s : sinks) {
    s.rate = s.sample_rate > 0 ? s.sample_rate : dec->sample_rate;
    s.layout_channels = s.channels > 0 ? s.channels : std::min(2, dec->ch_layout.nb_channels);
    resamplers.push_back(std::make_unique<Resampler>(path, s.rate, s.layout_channels, s.take, warnings));
    resamplers.back()->setup(dec->sample_fmt, dec->sample_rate, dec->ch_layout);
  }
  const bool broken = DecodeLoop(path, fmt.get(), dec.get(), stream, resamplers, warnings).run();
  for (const auto& r : resamplers)
    if (r->frames_out() == 0)
      throw input_error(path + ": no audio could be decoded" + (broken ? " (the stream is corrupt from the start)" : ""));
  return warnings;
}

struct AudioFileReader::Impl {
  std::string path;
  std::vector<std::string> warnings;
  std::unique_ptr<AVFormatContext, FormatCloser> fmt;
  std::unique_ptr<AVCodecContext, CodecCloser> dec;
  std::vector<std::unique_ptr<Resampler>> resamplers;  // one
  std::unique_ptr<DecodeLoop> loop;
  int rate = 0, channels = 0;
  std::vector<float> pending;  // decoded, not yet read: pending[head..]
  size_t head = 0;
  size_t pending_frames() const { return (pending.size() - head) / channels; }
};

AudioFileReader::AudioFileReader(const std::string& path, int sample_rate, int channels) : impl_(new Impl) {
  Impl& m = *impl_;
  m.path = path;
  m.fmt = open_container(path);
  int stream = -1;
  m.dec = open_decoder(path, m.fmt.get(), stream);
  m.rate = sample_rate > 0 ? sample_rate : m.dec->sample_rate;
  m.channels = channels > 0 ? channels : std::min(2, m.dec->ch_layout.nb_channels);
  auto take = [&m](const float* x, size_t frames) { m.pending.insert(m.pending.end(), x, x + frames * m.channels); };
  m.resamplers.push_back(std::make_unique<Resampler>(m.path, m.rate, m.channels, take, m.warnings));
  m.resamplers.back()->setup(m.dec->sample_fmt, m.dec->sample_rate, m.dec->ch_layout);
  m.loop = std::make_unique<DecodeLoop>(m.path, m.fmt.get(), m.dec.get(), stream, m.resamplers, m.warnings);
}

AudioFileReader::~AudioFileReader() = default;
int AudioFileReader::sample_rate() const { return impl_->rate; }
int AudioFileReader::channels() const { return impl_->channels; }
const std::vector<std::string>& AudioFileReader::warnings() const { return impl_->warnings; }

size_t AudioFileReader::read(float* dst, size_t frames) {
  Impl& m = *impl_;
  if (m.head > 0 && m.head * 2 > m.pending.size()) {  // keep the buffer a few packets long
    m.pending.erase(m.pending.begin(), m.pending.begin() + static_cast<std::ptrdiff_t>(m.head));
    m.head = 0;
  }
  while (m.pending_frames() < frames && m.loop->step()) {
  }
  if (m.pending_frames() == 0 && m.resamplers[0]->frames_out() == 0)
    throw input_error(m.path + ": no audio could be decoded" +
                      (m.loop->broken() ? " (the stream is corrupt from the start)" : ""));
  const size_t n = std::min(frames, m.pending_frames());
  std::copy_n(m.pending.begin() + static_cast<std::ptrdiff_t>(m.head), n * m.channels, dst);
  m.head += n * m.channels;
  return n;
}

size_t AudioBufferReader::read(float* dst, size_t frames) {
  const size_t total = audio_.channels ? audio_.samples.size() / audio_.channels : 0;
  const size_t n = std::min(frames, total - pos_);
  std::copy_n(audio_.samples.begin() + static_cast<std::ptrdiff_t>(pos_ * audio_.channels), n * audio_.channels, dst);
  pos_ += n;
  return n;
}

void probe_audio(const std::string& path) {
  auto fmt = open_container(path);
  int stream = -1;
  open_decoder(path, fmt.get(), stream);
}

Audio decode_audio(const std::string& path, int sample_rate, int channels) {
  Audio out;
  std::vector<AudioSink> sinks(1);
  sinks[0].sample_rate = sample_rate;
  sinks[0].channels = channels;
  sinks[0].take = [&](const float* x, size_t frames) { out.samples.insert(out.samples.end(), x, x + frames * sinks[0].layout_channels); };
  out.warnings = decode_audio_blocks(path, sinks);
  out.sample_rate = sinks[0].rate;
  out.channels = sinks[0].layout_channels;
  return out;
}

void write_wav(const std::string& path, const std::vector<float>& x, int sample_rate, int channels) {
  AtomicFile file(path);
  FILE* f = file.stream();
  auto u32 = [&](uint32_t v) { std::fwrite(&v, 4, 1, f); };
  auto u16 = [&](uint16_t v) { std::fwrite(&v, 2, 1, f); };
  const uint32_t data_bytes = static_cast<uint32_t>(x.size() * 2);
  std::fwrite("RIFF", 1, 4, f);
  u32(36 + data_bytes);
  std::fwrite("WAVEfmt ", 1, 8, f);
  u32(16);
  u16(1);
  u16(static_cast<uint16_t>(channels));
  u32(static_cast<uint32_t>(sample_rate));
  u32(static_cast<uint32_t>(sample_rate * channels * 2));
  u16(static_cast<uint16_t>(channels * 2));
  u16(16);
  std::fwrite("data", 1, 4, f);
  u32(data_bytes);
  std::vector<int16_t> pcm(x.size());
  for (size_t i = 0; i < x.size(); ++i) pcm[i] = static_cast<int16_t>(std::lround(std::clamp(x[i], -1.0f, 1.0f) * 32767.0f));
  std::fwrite(pcm.data(), 2, pcm.size(), f);
  file.commit();
}

}  // namespace dg
