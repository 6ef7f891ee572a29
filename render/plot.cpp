#include "render/plot.h"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "host/util/error.h"
#include "host/util/atomic_file.h"
#include "render/oiio_module/oiio_writer.h"

namespace dg {

namespace {

// The OpenImageIO writer lives in a module loaded on first use (see oiio_writer.cpp for why):
// next to the executable, else where this build tree put it.
DgOiioWriteRgb8 oiio_writer() {
  static const auto loaded = []() -> std::pair<DgOiioWriteRgb8, std::string> {
    std::vector<std::string> candidates;
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) candidates.push_back((exe.parent_path() / DG_OIIO_MODULE_NAME).string());
    candidates.push_back(DG_OIIO_MODULE_BUILD_PATH);
    std::string errors;
    for (const auto& c : candidates) {
      if (!std::filesystem::exists(c, ec)) continue;
      void* h = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!h) {
        errors += std::string("; ") + ::dlerror();
        continue;
      }
      if (auto f = reinterpret_cast<DgOiioWriteRgb8>(::dlsym(h, "dg_oiio_write_rgb8"))) return {f, ""};
      errors += "; " + c + " has no dg_oiio_write_rgb8";
    }
    return {nullptr, std::string("cannot write images: the OpenImageIO writer module ") + DG_OIIO_MODULE_NAME +
                         " is neither next to the program nor at " + DG_OIIO_MODULE_BUILD_PATH + errors};
  }();
  if (!loaded.first) throw Error(ErrorKind::Output, loaded.second);
  return loaded.first;
}

}  // namespace

void write_image(const std::string& path, int width, int height, const unsigned char* rgb) {
  // OpenImageIO picks the format from the extension, so the temporary keeps it.
  const std::filesystem::path p(path);
  std::error_code ec0;
  if (std::filesystem::exists(p, ec0) && !std::filesystem::is_regular_file(p, ec0))
    throw output_error(path + ": exists and is not a regular file");
  const DgOiioWriteRgb8 write = oiio_writer();
  const std::string tmp = begin_partial(path);
  char error[512] = "";
  if (!write(path.c_str(), tmp.c_str(), width, height, rgb, error, sizeof error)) {
    std::filesystem::remove(tmp, ec0);
    throw output_error(path + ": " + error);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp);
    throw output_error(path + ": cannot rename into place (" + ec.message() + ")");
  }
}

namespace {

struct Canvas {
  int w, h;
  std::vector<unsigned char> px;
  Canvas(int w_, int h_) : w(w_), h(h_), px(static_cast<size_t>(w_) * h_ * 3, 255) {}
  void set(int x, int y, const unsigned char* c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    std::copy(c, c + 3, &px[(static_cast<size_t>(y) * w + x) * 3]);
  }
  void line(double x0, double y0, double x1, double y1, const unsigned char* c) {
    const int n = static_cast<int>(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
    for (int i = 0; i <= n; ++i) {
      const double t = double(i) / n;
      set(static_cast<int>(std::lround(x0 + (x1 - x0) * t)), static_cast<int>(std::lround(y0 + (y1 - y0) * t)), c);
      set(static_cast<int>(std::lround(x0 + (x1 - x0) * t)), static_cast<int>(std::lround(y0 + (y1 - y0) * t)) + 1, c);
    }
  }
};

}  // namespace

void write_feature_plot(const std::string& path, double fps, const std::vector<float>& asc_beat,
                        const std::vector<float>& mc_stop, const std::vector<float>& asc_intensity,
                        const std::vector<float>& mc_intensity) {
  const int W = 1600, H = 700, margin = 40;
  Canvas c(W, H);
  const unsigned char red[3] = {210, 40, 40}, blue[3] = {40, 80, 210}, grey[3] = {200, 200, 200}, black[3] = {0, 0, 0};
  const size_t n = std::max({asc_beat.size(), mc_stop.size(), size_t(2)});
  auto x_of = [&](size_t i) { return margin + double(i) / (n - 1) * (W - 2 * margin); };
  // Grid: one line per second.
  for (double s = 0; s * fps < n; s += 1)
    c.line(x_of(static_cast<size_t>(s * fps)), margin, x_of(static_cast<size_t>(s * fps)), H - margin, grey);
  auto panel = [&](int top, int bottom, const std::vector<float>& a, const std::vector<float>& b, bool bars) {
    c.line(margin, bottom, W - margin, bottom, black);
    float lo = 0, hi = 1e-6f;
    for (float v : a) lo = std::min(lo, v), hi = std::max(hi, v);
    for (float v : b) lo = std::min(lo, v), hi = std::max(hi, v);
    auto y_of = [&](float v) { return bottom - (v - lo) / (hi - lo) * (bottom - top); };
    for (size_t i = 0; i < a.size(); ++i) {
      if (bars) {
        if (a[i] > 0) c.line(x_of(i), y_of(0), x_of(i), y_of(a[i]), red);
      } else if (i > 0) {
        c.line(x_of(i - 1), y_of(a[i - 1]), x_of(i), y_of(a[i]), red);
      }
    }
    for (size_t i = 1; i < b.size(); ++i) c.line(x_of(i - 1), y_of(b[i - 1]), x_of(i), y_of(b[i]), blue);
  };
  panel(margin, H / 2 - 10, asc_beat, mc_stop, true);
  panel(H / 2 + 10, H - margin, asc_intensity, mc_intensity, false);
  write_image(path, W, H, c.px.data());
}

}  // namespace dg
