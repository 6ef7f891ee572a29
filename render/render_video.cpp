#include "render/render_video.h"

#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "host/util/error.h"
#include "host/util/interrupt.h"
#include "host/util/stopwatch.h"
#include "render/plot.h"

namespace dg {

namespace {

// A ring of frame buffers between the render thread (the producer) and the caller's thread,
// which converts and encodes (the consumer), so both cores work.
class FrameRing {
 public:
  FrameRing(size_t bytes, int slots) : slots_(slots, std::vector<unsigned char>(bytes)) {}
  // Producer: the buffer for frame i once there is room, or nullptr when stopped.
  unsigned char* slot_for(int64_t i) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return stop_ || filled_ - consumed_ < static_cast<int64_t>(slots_.size()); });
    return stop_ ? nullptr : slots_[i % slots_.size()].data();
  }
  void filled() { advance(filled_); }
  void fail(std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(mu_);
    error_ = e;
    stop_ = true;
    cv_.notify_all();
  }
  // Consumer: frame i once it is rendered; rethrows the producer's error.
  const unsigned char* frame(int64_t i) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return stop_ || filled_ > i; });
    if (error_) std::rethrow_exception(error_);
    return slots_[i % slots_.size()].data();
  }
  void consumed() { advance(consumed_); }
  void stop() {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    cv_.notify_all();
  }

 private:
  void advance(int64_t& counter) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counter;
    }
    cv_.notify_all();
  }
  std::vector<std::vector<unsigned char>> slots_;
  std::mutex mu_;
  std::condition_variable cv_;
  int64_t filled_ = 0, consumed_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

// The outputs a render job writes each frame to: the video, and/or numbered PNG files.
struct FrameSinks {
  explicit FrameSinks(const RenderJob& job) : job_(job) {
    if (!job.frames_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(job.frames_dir, ec);
      if (!std::filesystem::is_directory(job.frames_dir, ec))
        throw output_error(job.frames_dir + ": cannot create the frames folder");
    }
    if (!job.mp4.empty()) writer_ = std::make_unique<VideoWriter>(job.mp4, job.video, job.audio);
  }
  void add(int64_t i, const unsigned char* px) {
    if (writer_) writer_->add_frame(px);
    if (job_.frames_dir.empty()) return;
    char name[64];
    std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(i));
    write_image((std::filesystem::path(job_.frames_dir) / name).string(), job_.render.width, job_.render.height, px);
  }
  void finish() {
    if (writer_) writer_->finish();
  }

 private:
  const RenderJob& job_;
  std::unique_ptr<VideoWriter> writer_;
};

}  // namespace

RenderStats render_dance(const PoseView& frames, const RenderJob& job) {
  const Stopwatch total;
  FrameSinks sinks(job);
  const Rasterizer raster(job.render);
  // Planned as the render thread reaches each block of frames, on that thread (the frames' store
  // serves one thread).
  CameraPlan cam(frames, job.render);
  const int64_t n = static_cast<int64_t>(frames.size());
  FrameRing ring(static_cast<size_t>(job.render.width) * job.render.height * 3, 4);
  double render_seconds = 0;
  std::thread producer([&] {
    try {
      for (int64_t i = 0; i < n; ++i) {
        unsigned char* px = ring.slot_for(i);
        if (!px) return;
        const Stopwatch watch;
        const CameraView& view = cam(static_cast<size_t>(i));
        raster.render(frames[i], view.eye, view.target, cam.vertical_fov(), cam.floor_y(), px);
        render_seconds += watch.seconds();
        ring.filled();
      }
    } catch (...) {
      ring.fail(std::current_exception());
    }
  });
  try {
    for (int64_t i = 0; i < n; ++i) {
      const unsigned char* px = ring.frame(i);
      throw_if_interrupted();
      sinks.add(i, px);
      ring.consumed();
      if (job.progress) job.progress(i + 1, n);
    }
    ring.stop();
    producer.join();
    sinks.finish();
  } catch (...) {
    ring.stop();
    if (producer.joinable()) producer.join();
    throw;
  }
  RenderStats st;
  st.frames = n;
  st.render_seconds = render_seconds;
  st.seconds = total.seconds();
  return st;
}

}  // namespace dg
