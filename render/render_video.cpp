#include "render/render_video.h"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "host/util/error.h"
#include "host/util/interrupt.h"
#include "render/plot.h"

namespace dg {

RenderStats render_dance(const std::vector<Pose>& frames, const RenderJob& job) {
  using Clock = std::chrono::steady_clock;
  RenderStats st;
  const auto t0 = Clock::now();
  const int W = job.render.width, H = job.render.height;
  const size_t bytes = static_cast<size_t>(W) * H * 3;
  if (!job.frames_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(job.frames_dir, ec);
    if (!std::filesystem::is_directory(job.frames_dir, ec)) throw output_error(job.frames_dir + ": cannot create the frames folder");
  }
  std::unique_ptr<VideoWriter> writer;
  if (!job.mp4.empty()) {
    static const Audio kNoAudio;
    writer = std::make_unique<VideoWriter>(job.mp4, job.video, job.audio ? *job.audio : kNoAudio);
  }
  Rasterizer raster(job.render);
  const CameraPath cam = plan_camera(frames, job.render);
  const double floor_y = floor_height(frames);
  const int64_t n = static_cast<int64_t>(frames.size());

  // A ring of frame buffers between the render thread and this (encoding) thread.
  constexpr int kRing = 4;
  std::vector<std::vector<unsigned char>> ring(kRing, std::vector<unsigned char>(bytes));
  std::mutex mu;
  std::condition_variable cv;
  int64_t rendered = 0, consumed = 0;
  bool stop = false;
  std::exception_ptr render_error;
  double render_seconds = 0;
  std::thread producer([&] {
    try {
      for (int64_t i = 0; i < n; ++i) {
        {
          std::unique_lock<std::mutex> lock(mu);
          cv.wait(lock, [&] { return stop || rendered - consumed < kRing; });
          if (stop) return;
        }
        const auto r0 = Clock::now();
        raster.render(frames[i], cam.eye[i], cam.target[i], cam.vertical_fov, floor_y, ring[i % kRing].data());
        render_seconds += std::chrono::duration<double>(Clock::now() - r0).count();
        {
          std::lock_guard<std::mutex> lock(mu);
          ++rendered;
        }
        cv.notify_all();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      render_error = std::current_exception();
      stop = true;
      cv.notify_all();
    }
  });
  auto stop_producer = [&] {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    cv.notify_all();
    producer.join();
  };
  try {
    for (int64_t i = 0; i < n; ++i) {
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return stop || rendered > i; });
        if (render_error) std::rethrow_exception(render_error);
      }
      throw_if_interrupted();
      const unsigned char* px = ring[i % kRing].data();
      if (writer) writer->add_frame(px);
      if (!job.frames_dir.empty()) {
        char name[64];
        std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(i));
        write_image((std::filesystem::path(job.frames_dir) / name).string(), W, H, px);
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        ++consumed;
      }
      cv.notify_all();
      if (job.progress) job.progress(i + 1, n);
    }
    stop_producer();
    if (writer) writer->finish();
  } catch (...) {
    if (producer.joinable()) stop_producer();
    throw;
  }
  st.frames = n;
  st.render_seconds = render_seconds;
  st.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return st;
}

}  // namespace dg
