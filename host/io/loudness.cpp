#include "host/io/loudness.h"

extern "C" {
#include <libavfilter/avfilter.h>
#include <libavfilter/buffersink.h>
#include <libavfilter/buffersrc.h>
#include <libavutil/channel_layout.h>
#include <libavutil/dict.h>
#include <libavutil/frame.h>
#include <libavutil/log.h>
}

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "host/io/av_error.h"
#include "host/util/error.h"
#include "host/util/interrupt.h"

namespace dg {
namespace {

struct GraphCloser {
  void operator()(AVFilterGraph* g) const { avfilter_graph_free(&g); }
};

double metadata_value(const AVFrame* f, const char* key, double fallback) {
  const AVDictionaryEntry* e = av_dict_get(f->metadata, key, nullptr, 0);
  if (!e) return fallback;
  char* end = nullptr;
  const double v = std::strtod(e->value, &end);
  return (end != e->value && std::isfinite(v)) ? v : fallback;
}

}  // namespace

// abuffer -> ebur128 (metadata=1: 100 ms frames that carry M, I and LRA) -> abuffersink; the
// graph inserts the resampler to the 48 kHz double format the meter takes.
class LoudnessMeter::Graph {
 public:
  Graph(int sample_rate, int channels, const std::string& name) : name_(name), graph_(avfilter_graph_alloc()) {
    av_log_set_level(AV_LOG_FATAL);  // the meter logs its summary at INFO on close
    if (!graph_) fail("cannot allocate the filter graph", AVERROR(ENOMEM));
    const std::string args = "time_base=1/" + std::to_string(sample_rate) + ":sample_rate=" + std::to_string(sample_rate) +
                             ":sample_fmt=flt:channel_layout=" + (channels == 1 ? "mono" : "stereo");
    check(avfilter_graph_create_filter(&src_, avfilter_get_by_name("abuffer"), "in", args.c_str(), nullptr, graph_.get()), "abuffer");
    check(avfilter_graph_create_filter(&meter_, avfilter_get_by_name("ebur128"), "r128", "metadata=1", nullptr, graph_.get()), "ebur128");
    check(avfilter_graph_create_filter(&sink_, avfilter_get_by_name("abuffersink"), "out", nullptr, nullptr, graph_.get()), "abuffersink");
    check(avfilter_link(src_, 0, meter_, 0), "link");
    check(avfilter_link(meter_, 0, sink_, 0), "link");
    check(avfilter_graph_config(graph_.get(), nullptr), "configure");
  }
  void push(const float* interleaved, int samples, int channels, int sample_rate) {
    std::unique_ptr<AVFrame, FrameCloser> f(av_frame_alloc());
    if (!f) fail("cannot allocate a frame", AVERROR(ENOMEM));
    f->format = AV_SAMPLE_FMT_FLT;
    f->sample_rate = sample_rate;
    f->nb_samples = samples;
    f->pts = pts_;
    av_channel_layout_default(&f->ch_layout, channels);
    check(av_frame_get_buffer(f.get(), 0), "frame buffer");
    std::memcpy(f->data[0], interleaved, sizeof(float) * static_cast<size_t>(samples) * channels);
    pts_ += samples;
    check(av_buffersrc_add_frame_flags(src_, f.get(), 0), "push");
    drain();
  }
  void finish() {
    check(av_buffersrc_add_frame_flags(src_, nullptr, 0), "flush");
    drain();
  }
  Loudness result() { return std::move(out_); }

 private:
  void drain() {
    std::unique_ptr<AVFrame, FrameCloser> f(av_frame_alloc());
    while (true) {
      const int err = av_buffersink_get_frame(sink_, f.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      check(err, "pull");
      // A frame without the meter's metadata (the remainder the flush passes on) carries no reading.
      if (av_dict_get(f->metadata, "lavfi.r128.M", nullptr, 0)) {
        const double m = metadata_value(f.get(), "lavfi.r128.M", Loudness::kFloorLufs);
        out_.momentary_lufs.push_back(static_cast<float>(std::max(Loudness::kFloorLufs, m)));
        out_.integrated_lufs = std::max(Loudness::kFloorLufs, metadata_value(f.get(), "lavfi.r128.I", Loudness::kFloorLufs));
        out_.range_lu = std::max(0.0, metadata_value(f.get(), "lavfi.r128.LRA", 0.0));
      }
      av_frame_unref(f.get());
    }
  }
  void check(int err, const char* what) {
    if (err < 0) fail(std::string("libavfilter ") + what, err);
  }
  [[noreturn]] void fail(const std::string& what, int err) {
    throw internal_error(name_ + ": loudness meter: " + what + " failed (" + av_error_text(err) + ")");
  }
  std::string name_;
  std::unique_ptr<AVFilterGraph, GraphCloser> graph_;
  AVFilterContext* src_ = nullptr;
  AVFilterContext* meter_ = nullptr;
  AVFilterContext* sink_ = nullptr;
  int64_t pts_ = 0;
  Loudness out_;
};

LoudnessMeter::LoudnessMeter(int sample_rate, int channels, const std::string& name)
    : sample_rate_(sample_rate), channels_(channels) {
  if (channels != 1 && channels != 2) throw internal_error(name + ": loudness meter takes 1 or 2 channels, not " + std::to_string(channels));
  graph_ = std::make_unique<Graph>(sample_rate, channels, name);
}

LoudnessMeter::~LoudnessMeter() = default;

void LoudnessMeter::push(const float* interleaved, size_t frames) {
  constexpr size_t kBlock = 4096;
  for (size_t at = 0; at < frames; at += kBlock) {
    if ((blocks_++ % 64) == 0) throw_if_interrupted();  // a 3-hour song takes seconds to measure
    const int n = static_cast<int>(std::min(kBlock, frames - at));
    graph_->push(interleaved + at * channels_, n, channels_, sample_rate_);
  }
}

Loudness LoudnessMeter::finish() {
  graph_->finish();
  return graph_->result();
}

double Loudness::momentary_at(double t) const {
  if (momentary_lufs.empty()) return kFloorLufs;
  // Value i covers the 400 ms ending at (i + 1) / rate: its centre is (i + 1) / rate - 0.2 s.
  const double x = std::clamp((t + 0.2) * momentary_rate - 1.0, 0.0, double(momentary_lufs.size() - 1));
  const size_t a = static_cast<size_t>(x);
  const size_t b = std::min(a + 1, momentary_lufs.size() - 1);
  const double w = x - double(a);
  return momentary_lufs[a] * (1 - w) + momentary_lufs[b] * w;
}

Loudness measure_loudness(const std::vector<float>& interleaved, int sample_rate, int channels, const std::string& name) {
  LoudnessMeter meter(sample_rate, channels, name);
  meter.push(interleaved.data(), interleaved.size() / std::max(1, channels));
  return meter.finish();
}

}  // namespace dg
