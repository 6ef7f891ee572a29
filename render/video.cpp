#include "render/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}


#include <cstdio>
#include <filesystem>

#include "host/util/error.h"
#include "host/io/av_error.h"
#include "host/util/atomic_file.h"

namespace dg {

const std::vector<ParamDecl<VideoOptions>>& VideoOptions::params() {
  static const std::vector<ParamDecl<VideoOptions>> table = {
      {"crf", "", 0, 51, &VideoOptions::crf, "H.264 quality (lower is better; 18-23 look clean)"},
      {"preset", "", 0, 0, &VideoOptions::preset, "x264 preset (slower ones compress better)",
       {"ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow"}},
      {"audio-bitrate", "bit/s", 32000, 512000, &VideoOptions::audio_bitrate, "AAC bit rate of the song's audio"},
  };
  return table;
}

namespace {

// libx264 (Debian's r3095) with its AVX-512 code is not reproducible in this program: the
// same YUV frames (hashed on entry to the encoder) gave a different bitstream in about one run
// in six, one GOP at a time, with the Vulkan backend on a loaded machine. The output changed
// with the heap's layout (a fixed malloc mmap threshold hid it), not with our frames or their
// padding, which points at code reading memory it did not write. Limited to AVX2 the same
// test gave 0 differences in 44 runs. x264 turns AVX-512 on when all five of these exist.
bool x264_would_use_avx512() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512cd") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
}

}  // namespace

struct VideoWriter::Impl {
  std::string path, temp;
  VideoOptions opt;
  AudioSource* audio = nullptr;
  std::vector<float> audio_block;  // one AAC frame, interleaved, as read
  bool audio_done = false;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* venc = nullptr;
  AVCodecContext* aenc = nullptr;
  AVStream* vst = nullptr;
  AVStream* ast = nullptr;
  SwsContext* sws = nullptr;
  AVFrame* vframe = nullptr;
  AVFrame* aframe = nullptr;
  AVPacket* pkt = nullptr;
  int64_t frame_index = 0;
  int64_t audio_pos = 0;  // samples (per channel) written
  bool header_written = false, finished = false;

  [[noreturn]] void fail(const std::string& what, int e) { throw output_error(path + ": " + what + " (" + av_error_text(e) + ")"); }

  void write_packets(AVCodecContext* enc, AVStream* st) {
    while (true) {
      int r = avcodec_receive_packet(enc, pkt);
      if (r == AVERROR(EAGAIN) || r == AVERROR_EOF) return;
      if (r < 0) fail("encoding failed", r);
      av_packet_rescale_ts(pkt, enc->time_base, st->time_base);
      pkt->stream_index = st->index;
      r = av_interleaved_write_frame(fmt, pkt);
      if (r < 0) fail("writing failed (disk full?)", r);
    }
  }

  // Audio in whole AAC frames until `until` samples per channel are written (or all of it at the
  // end); only the stream's last frame is short.
  void write_audio(int64_t until) {
    if (!aenc) return;
    const int ch = audio->channels();
    const int fs = aenc->frame_size > 0 ? aenc->frame_size : 1024;
    audio_block.resize(static_cast<size_t>(fs) * ch);
    while (audio_pos < until && !audio_done) {
      const int n = static_cast<int>(audio->read(audio_block.data(), fs));
      audio_done = n < fs;
      if (n == 0) return;
      int r = av_frame_make_writable(aframe);
      if (r < 0) fail("audio frame", r);
      aframe->nb_samples = n;
      for (int c = 0; c < ch; ++c) {
        float* dst = reinterpret_cast<float*>(aframe->data[c]);
        for (int i = 0; i < n; ++i) dst[i] = audio_block[static_cast<size_t>(i) * ch + c];
      }
      aframe->pts = audio_pos;
      audio_pos += n;
      r = avcodec_send_frame(aenc, aframe);
      if (r < 0) fail("audio encoding", r);
      write_packets(aenc, ast);
    }
  }

  ~Impl() {
    if (sws) sws_freeContext(sws);
    av_frame_free(&vframe);
    av_frame_free(&aframe);
    av_packet_free(&pkt);
    avcodec_free_context(&venc);
    avcodec_free_context(&aenc);
    if (fmt) {
      if (fmt->pb) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
    }
    if (!finished && !temp.empty()) std::remove(temp.c_str());
  }
};

VideoWriter::VideoWriter(const std::string& path, const VideoOptions& o, AudioSource* audio) : impl_(new Impl) {
  Impl& m = *impl_;
  m.path = path;
  m.opt = o;
  m.audio = audio && audio->sample_rate() > 0 && audio->channels() > 0 ? audio : nullptr;
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw output_error(path + ": is a directory");
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec)) throw output_error(path + ": exists and is not a regular file");
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec)) throw output_error(path + ": folder " + parent.string() + " does not exist");
  if (o.width % 2 || o.height % 2) throw usage_error("video width and height must be even");
  m.temp = begin_partial(path);
  av_log_set_level(AV_LOG_ERROR);
  int r = avformat_alloc_output_context2(&m.fmt, nullptr, "mp4", m.temp.c_str());
  if (r < 0 || !m.fmt) m.fail("cannot create an MP4 muxer", r);

  const AVCodec* vc = avcodec_find_encoder_by_name("libx264");
  if (!vc) throw output_error(path + ": libavcodec has no libx264 encoder");
  m.venc = avcodec_alloc_context3(vc);
  m.venc->width = o.width;
  m.venc->height = o.height;
  const AVRational rate = av_d2q(o.fps, 100000);
  m.venc->time_base = av_inv_q(rate);
  m.venc->framerate = rate;
  m.venc->pix_fmt = AV_PIX_FMT_YUV420P;
  m.venc->color_primaries = AVCOL_PRI_BT709;
  m.venc->color_trc = AVCOL_TRC_BT709;
  m.venc->colorspace = AVCOL_SPC_BT709;
  m.venc->color_range = AVCOL_RANGE_MPEG;
  m.venc->gop_size = static_cast<int>(o.fps * 2);
  if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER) m.venc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  av_opt_set(m.venc->priv_data, "preset", o.preset.c_str(), 0);
  if (x264_would_use_avx512()) av_opt_set(m.venc->priv_data, "x264-params", "asm=AVX2", 0);
  av_opt_set(m.venc->priv_data, "crf", std::to_string(o.crf).c_str(), 0);
  if ((r = avcodec_open2(m.venc, vc, nullptr)) < 0) m.fail("cannot open the H.264 encoder", r);
  m.vst = avformat_new_stream(m.fmt, nullptr);
  avcodec_parameters_from_context(m.vst->codecpar, m.venc);
  m.vst->time_base = m.venc->time_base;
  m.vst->avg_frame_rate = rate;

  if (m.audio) {
    const int audio_rate = m.audio->sample_rate();
    const AVCodec* ac = avcodec_find_encoder(AV_CODEC_ID_AAC);
    if (!ac) throw output_error(path + ": libavcodec has no AAC encoder");
    m.aenc = avcodec_alloc_context3(ac);
    m.aenc->sample_fmt = AV_SAMPLE_FMT_FLTP;
    m.aenc->sample_rate = audio_rate;
    av_channel_layout_default(&m.aenc->ch_layout, m.audio->channels());
    m.aenc->bit_rate = o.audio_bitrate;
    m.aenc->time_base = AVRational{1, audio_rate};
    if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER) m.aenc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    if ((r = avcodec_open2(m.aenc, ac, nullptr)) < 0) m.fail("cannot open the AAC encoder", r);
    m.ast = avformat_new_stream(m.fmt, nullptr);
    avcodec_parameters_from_context(m.ast->codecpar, m.aenc);
    m.ast->time_base = m.aenc->time_base;
    m.aframe = av_frame_alloc();
    m.aframe->format = AV_SAMPLE_FMT_FLTP;
    av_channel_layout_copy(&m.aframe->ch_layout, &m.aenc->ch_layout);
    m.aframe->sample_rate = audio_rate;
    m.aframe->nb_samples = m.aenc->frame_size > 0 ? m.aenc->frame_size : 1024;
    if ((r = av_frame_get_buffer(m.aframe, 0)) < 0) m.fail("audio buffer", r);
  }
  if ((r = avio_open(&m.fmt->pb, m.temp.c_str(), AVIO_FLAG_WRITE)) < 0) m.fail("cannot write", r);
  AVDictionary* opts = nullptr;
  // delay_moov writes the moov after the first fragment, when the streams' first timestamps are
  // known: without it movenc writes no edit lists, and the video then starts at x264's B-frame
  // delay and the audio with its priming frame.
  av_dict_set(&opts, "movflags", o.fragmented ? "+frag_keyframe+empty_moov+delay_moov+default_base_moof" : "+faststart", 0);
  r = avformat_write_header(m.fmt, &opts);
  av_dict_free(&opts);
  if (r < 0) m.fail("cannot write the MP4 header", r);
  m.header_written = true;

  m.vframe = av_frame_alloc();
  m.vframe->format = AV_PIX_FMT_YUV420P;
  m.vframe->width = o.width;
  m.vframe->height = o.height;
  if ((r = av_frame_get_buffer(m.vframe, 0)) < 0) m.fail("video buffer", r);
  m.sws = sws_getContext(o.width, o.height, AV_PIX_FMT_RGB24, o.width, o.height, AV_PIX_FMT_YUV420P, SWS_BILINEAR,
                         nullptr, nullptr, nullptr);
  if (!m.sws) throw output_error(path + ": cannot set up the colour conversion");
  // BT.709 coefficients, full-range RGB in, limited-range YUV out.
  const int* coef = sws_getCoefficients(SWS_CS_ITU709);
  sws_setColorspaceDetails(m.sws, coef, 1, coef, 0, 0, 1 << 16, 1 << 16);
  m.pkt = av_packet_alloc();
}

VideoWriter::~VideoWriter() = default;

int64_t VideoWriter::frames() const { return impl_->frame_index; }

void VideoWriter::add_frame(const unsigned char* rgb) {
  Impl& m = *impl_;
  int r = av_frame_make_writable(m.vframe);
  if (r < 0) m.fail("video frame", r);
  const uint8_t* src[1] = {rgb};
  const int stride[1] = {m.opt.width * 3};
  sws_scale(m.sws, src, stride, 0, m.opt.height, m.vframe->data, m.vframe->linesize);
  m.vframe->pts = m.frame_index++;
  if ((r = avcodec_send_frame(m.venc, m.vframe)) < 0) m.fail("video encoding", r);
  m.write_packets(m.venc, m.vst);
  if (m.aenc) m.write_audio(static_cast<int64_t>(m.frame_index / m.opt.fps * m.audio->sample_rate()));
}

void VideoWriter::finish() {
  Impl& m = *impl_;
  if (m.aenc) {
    m.write_audio(INT64_MAX);
    avcodec_send_frame(m.aenc, nullptr);
    m.write_packets(m.aenc, m.ast);
  }
  avcodec_send_frame(m.venc, nullptr);
  m.write_packets(m.venc, m.vst);
  int r = av_write_trailer(m.fmt);
  if (r < 0) m.fail("cannot finish the MP4 (disk full?)", r);
  avio_closep(&m.fmt->pb);
  std::error_code ec;
  std::filesystem::rename(m.temp, m.path, ec);
  if (ec) throw output_error(m.path + ": cannot rename the finished video into place (" + ec.message() + ")");
  m.finished = true;
}

}  // namespace dg
