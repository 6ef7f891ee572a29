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
#include <memory>

#include "host/util/error.h"
#include "host/io/av_error.h"
#include "host/util/atomic_file.h"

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
struct FrameCloser {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketCloser {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};

}  // namespace

Audio decode_audio(const std::string& path, int sample_rate, int channels) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw input_error(path + ": no such file");
  if (fs::is_directory(path, ec)) throw input_error(path + ": is a directory, not an audio file");
  av_log_set_level(AV_LOG_FATAL);

  AVFormatContext* raw = nullptr;
  int err = avformat_open_input(&raw, path.c_str(), nullptr, nullptr);
  if (err < 0) throw input_error(path + ": not a readable audio file (" + av_error_text(err) + ")");
  std::unique_ptr<AVFormatContext, FormatCloser> fmt(raw);
  // A header can declare anything: refuse implausible rates and channel counts before FFmpeg
  // sizes its probe buffers by them (a 109-byte WAV claiming 268 MHz took 25 s and 2 GB), and
  // rates too low for music (a 479-byte WAV at 1 Hz resampled to 24 minutes of garbage in 17 s).
  auto plausible = [&](const AVCodecParameters* cp) {
    if (cp->codec_type != AVMEDIA_TYPE_AUDIO) return;
    const bool rate_known = cp->sample_rate != 0;  // some containers only learn it from the codec
    if (cp->sample_rate > 768000 || cp->sample_rate < 0 || (rate_known && cp->sample_rate < 1000) ||
        cp->ch_layout.nb_channels > 64)
      throw input_error(path + ": implausible audio stream (" + std::to_string(cp->sample_rate) + " Hz, " +
                        std::to_string(cp->ch_layout.nb_channels) + " channels)");
  };
  for (unsigned i = 0; i < fmt->nb_streams; ++i) plausible(fmt->streams[i]->codecpar);
  fmt->probesize = 8 << 20;
  fmt->max_analyze_duration = 10 * AV_TIME_BASE;
  if ((err = avformat_find_stream_info(fmt.get(), nullptr)) < 0)
    throw input_error(path + ": cannot read stream information (" + av_error_text(err) + ")");
  const AVCodec* codec = nullptr;
  const int stream = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_AUDIO, -1, -1, &codec, 0);
  if (stream < 0 || !codec) throw input_error(path + ": contains no decodable audio stream");
  AVStream* st = fmt->streams[stream];
  plausible(st->codecpar);
  std::unique_ptr<AVCodecContext, CodecCloser> dec(avcodec_alloc_context3(codec));
  if (!dec) throw std::bad_alloc();
  avcodec_parameters_to_context(dec.get(), st->codecpar);
  if ((err = avcodec_open2(dec.get(), codec, nullptr)) < 0)
    throw input_error(path + ": cannot open the " + codec->name + " decoder (" + av_error_text(err) + ")");
  if (dec->sample_rate <= 0 || dec->ch_layout.nb_channels <= 0)
    throw input_error(path + ": audio stream has no sample rate or channels");
  if (dec->sample_rate < 1000)
    throw input_error(path + ": implausible audio stream (" + std::to_string(dec->sample_rate) + " Hz)");

  Audio out;
  out.sample_rate = sample_rate > 0 ? sample_rate : dec->sample_rate;
  out.channels = channels > 0 ? channels : std::min(2, dec->ch_layout.nb_channels);
  AVChannelLayout out_layout;
  av_channel_layout_default(&out_layout, out.channels);
  // The resampler is set up for the stream's declared format, rate and channels, and again
  // whenever a decoded frame differs from them: a stream may change mid-way (a fuzzed MPEG-1
  // file switched layouts, and swr read a channel plane the frame did not have).
  struct SwrInput {
    int format = -1, rate = 0, channels = 0;
  } swr_in;
  std::unique_ptr<SwrContext, SwrCloser> swr;
  auto make_swr = [&](int format, int rate, const AVChannelLayout& layout) {
    AVChannelLayout in_layout;
    if (layout.order == AV_CHANNEL_ORDER_UNSPEC)
      av_channel_layout_default(&in_layout, layout.nb_channels);
    else
      av_channel_layout_copy(&in_layout, &layout);
    SwrContext* swr_raw = nullptr;
    const int e = swr_alloc_set_opts2(&swr_raw, &out_layout, AV_SAMPLE_FMT_FLT, out.sample_rate, &in_layout,
                                      static_cast<AVSampleFormat>(format), rate, 0, nullptr);
    av_channel_layout_uninit(&in_layout);
    swr.reset(swr_raw);
    if (e < 0 || swr_init(swr.get()) < 0) throw input_error(path + ": cannot convert this audio format");
    swr_in = {format, rate, layout.nb_channels};
  };
  make_swr(dec->sample_fmt, dec->sample_rate, dec->ch_layout);

  std::unique_ptr<AVFrame, FrameCloser> frame(av_frame_alloc());
  std::unique_ptr<AVPacket, PacketCloser> pkt(av_packet_alloc());
  double decoded_seconds = 0;
  bool broken = false;
  // swr writes into a reused scratch buffer (sized for the largest frame seen), and only what it
  // produced is appended: resizing the output up to swr's bound and back zero-filled every frame.
  std::vector<float> chunk;
  auto resample = [&](const AVFrame* f) {
    const int in_n = f ? f->nb_samples : 0;
    const int max_out = swr_get_out_samples(swr.get(), in_n);
    if (max_out <= 0) return;
    const size_t bound = static_cast<size_t>(max_out) * out.channels;
    if (chunk.size() < bound) chunk.resize(bound);
    uint8_t* dst = reinterpret_cast<uint8_t*>(chunk.data());
    const int got = swr_convert(swr.get(), &dst, max_out, f ? const_cast<const uint8_t**>(f->extended_data) : nullptr, in_n);
    if (got > 0) out.samples.insert(out.samples.end(), chunk.begin(), chunk.begin() + static_cast<ptrdiff_t>(got) * out.channels);
  };
  auto convert = [&](const AVFrame* f) {
    if (f && (f->format != swr_in.format || f->sample_rate != swr_in.rate || f->ch_layout.nb_channels != swr_in.channels)) {
      if (f->sample_rate < 1000 || f->sample_rate > 768000 || f->ch_layout.nb_channels < 1 ||
          f->ch_layout.nb_channels > 64 || f->format < 0) {
        if (!broken)
          out.warnings.push_back(path + ": implausible audio frame at " + std::to_string(decoded_seconds) + " s; skipped");
        broken = true;
        return;
      }
      resample(nullptr);  // flush what the old resampler holds
      make_swr(f->format, f->sample_rate, f->ch_layout);
    }
    resample(f);
  };
  auto drain = [&]() {
    while (true) {
      int r = avcodec_receive_frame(dec.get(), frame.get());
      if (r == AVERROR(EAGAIN) || r == AVERROR_EOF) return true;
      if (r < 0) return false;
      convert(frame.get());
      decoded_seconds += double(frame->nb_samples) / dec->sample_rate;
      av_frame_unref(frame.get());
    }
  };
  while (true) {
    err = av_read_frame(fmt.get(), pkt.get());
    if (err == AVERROR_EOF) break;
    if (err < 0) {
      out.warnings.push_back(path + ": reading stopped at " + std::to_string(decoded_seconds) + " s (" + av_error_text(err) +
                             "); using the audio decoded so far");
      broken = true;
      break;
    }
    if (pkt->stream_index == stream) {
      int s = avcodec_send_packet(dec.get(), pkt.get());
      if (s < 0 && s != AVERROR(EAGAIN)) {
        if (!broken)
          out.warnings.push_back(path + ": corrupt data at " + std::to_string(decoded_seconds) + " s (" + av_error_text(s) +
                                 "); skipped");
        broken = true;
      }
      if (!drain()) {
        out.warnings.push_back(path + ": decoding failed at " + std::to_string(decoded_seconds) + " s");
        broken = true;
      }
    }
    av_packet_unref(pkt.get());
  }
  avcodec_send_packet(dec.get(), nullptr);
  drain();
  convert(nullptr);  // flush the resampler
  // Float streams may carry anything: non-finite samples become silence, and magnitudes are bounded
  // (36 dB above full scale) so that the power spectrogram cannot overflow float.
  for (float& v : out.samples)
    v = std::isfinite(v) ? std::clamp(v, -kMaxSampleMagnitude, kMaxSampleMagnitude) : 0.0f;
  if (out.samples.empty())
    throw input_error(path + ": no audio could be decoded" + (broken ? " (the stream is corrupt from the start)" : ""));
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
