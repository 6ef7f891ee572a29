#include "render/plot.h"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <utility>

#include "host/util/error.h"
#include "host/util/atomic_file.h"
#include "render/oiio_module/oiio_writer.h"

namespace dg {

namespace {

// OpenImageIO lives in a module loaded on first use (see oiio_writer.cpp for why): next to the
// executable, else where this build tree put it.
struct OiioModule {
  DgOiioWriteRgb8 write = nullptr;
  DgOiioDrawText draw_text = nullptr;
};
const OiioModule& oiio_module() {
  static const auto loaded = []() -> std::pair<OiioModule, std::string> {
    // Beside the program, beside the object holding this code (the installed libdancegraph.so),
    // in the install's library folder as seen from its bin/ (DG_BIN_TO_LIBDIR), then where this
    // build tree put it.
    std::vector<std::string> candidates;
    std::error_code ec;
    std::vector<std::filesystem::path> dirs;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) dirs.push_back(exe.parent_path());
    Dl_info self{};
    if (::dladdr(reinterpret_cast<void*>(&write_image), &self) && self.dli_fname)
      dirs.push_back(std::filesystem::absolute(self.dli_fname, ec).parent_path());
    for (const auto& d : std::vector<std::filesystem::path>(dirs)) dirs.push_back((d / DG_BIN_TO_LIBDIR).lexically_normal());
    for (const auto& d : dirs) candidates.push_back((d / DG_OIIO_MODULE_NAME).string());
    candidates.push_back(DG_OIIO_MODULE_BUILD_PATH);
    std::string errors;
    for (const auto& c : candidates) {
      if (!std::filesystem::exists(c, ec)) continue;
      void* h = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!h) {
        errors += std::string("; ") + ::dlerror();
        continue;
      }
      OiioModule m;
      m.write = reinterpret_cast<DgOiioWriteRgb8>(::dlsym(h, "dg_oiio_write_rgb8"));
      m.draw_text = reinterpret_cast<DgOiioDrawText>(::dlsym(h, "dg_oiio_draw_text"));
      if (m.write && m.draw_text) {
        if (std::getenv("DANCEGRAPH_TRACE_MODULES")) std::fprintf(stderr, "dancegraph: loaded %s\n", c.c_str());
        return {m, ""};
      }
      errors += "; " + c + " lacks dg_oiio_write_rgb8 or dg_oiio_draw_text";
    }
    return {OiioModule{}, std::string("cannot write images: the OpenImageIO writer module ") + DG_OIIO_MODULE_NAME +
                              " is neither next to the program nor at " + DG_OIIO_MODULE_BUILD_PATH + errors};
  }();
  if (!loaded.first.write) throw Error(ErrorKind::Output, loaded.second);
  return loaded.first;
}

}  // namespace

void write_image(const std::string& path, int width, int height, const unsigned char* rgb) {
  // OpenImageIO picks the format from the extension, so the temporary keeps it.
  const std::filesystem::path p(path);
  std::error_code ec0;
  if (std::filesystem::exists(p, ec0) && !std::filesystem::is_regular_file(p, ec0))
    throw output_error(path + ": exists and is not a regular file");
  const DgOiioWriteRgb8 write = oiio_module().write;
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

struct Rgb {
  unsigned char r, g, b;
};
constexpr Rgb kRed{210, 40, 40}, kBlue{40, 80, 210}, kGrid{225, 225, 225}, kBlack{0, 0, 0}, kGreyText{70, 70, 70},
    kDownbeat{60, 60, 60}, kBoxFill{246, 246, 246};

// The plot as primitives in pixel coordinates, drawn in this order by either backend (raster or
// SVG), so that the PNG and the SVG show the same thing.
struct Scene {
  struct Box { double x0, y0, x1, y1; Rgb c; };
  struct Line { double x0, y0, x1, y1; Rgb c; double width; };
  struct Polyline { std::vector<std::pair<double, double>> pts; Rgb c; double width; };
  struct Text { double x, y; std::string s; int size; Rgb c; int align; };  // align: 0 left, 1 centre, 2 right
  int w = 0, h = 0;
  std::vector<Box> boxes;
  std::vector<Line> lines;
  std::vector<Polyline> polylines;
  std::vector<Text> texts;
};

// A round tick step giving at most max_ticks ticks over span: 1, 2, 2.5 or 5 times a power of ten.
double tick_step(double span, int max_ticks) {
  if (!(span > 0)) return 1;
  const double raw = span / max_ticks, p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

struct Panel {
  double x0, y0, x1, y1;  // the plotting area
  double lo, hi;          // value range
  size_t n;               // frames
  double x_of(double frame) const { return x0 + (n > 1 ? frame / double(n - 1) : 0.0) * (x1 - x0); }
  double y_of(double v) const { return y1 - (v - lo) / (hi - lo) * (y1 - y0); }
};

// The curve through every frame, or, when frames outnumber pixel columns, each column's minimum and
// maximum in the order they occur: what a line through every frame would cover, far fewer points.
std::vector<std::pair<double, double>> curve_points(const Panel& p, const std::vector<float>& v) {
  std::vector<std::pair<double, double>> pts;
  const size_t columns = static_cast<size_t>(p.x1 - p.x0);
  if (v.size() <= 2 * columns) {
    for (size_t i = 0; i < v.size(); ++i) pts.emplace_back(p.x_of(double(i)), p.y_of(v[i]));
    return pts;
  }
  for (size_t c = 0; c < columns; ++c) {
    const size_t a = c * v.size() / columns, b = std::max(a + 1, (c + 1) * v.size() / columns);
    size_t lo = a, hi = a;
    for (size_t i = a; i < b; ++i) {
      if (v[i] < v[lo]) lo = i;
      if (v[i] > v[hi]) hi = i;
    }
    const double x = p.x0 + double(c);
    pts.emplace_back(x, p.y_of(v[std::min(lo, hi)]));
    pts.emplace_back(x, p.y_of(v[std::max(lo, hi)]));
  }
  return pts;
}

void add_panel(Scene& s, const Panel& p, double fps, const std::string& heading, const std::vector<float>& red,
               const std::vector<float>& blue, bool red_bars, const std::vector<double>& downbeats_s) {
  const double seconds = p.n > 1 ? double(p.n - 1) / fps : 0.0;
  s.texts.push_back({p.x0, p.y0 - 10, heading, 16, kBlack, 0});
  // Value axis: grid lines and labels at round values.
  const double vstep = tick_step(p.hi - p.lo, 4);
  for (double v = std::ceil(p.lo / vstep) * vstep; v <= p.hi + 1e-9 * vstep; v += vstep) {
    s.lines.push_back({p.x0, p.y_of(v), p.x1, p.y_of(v), kGrid, 1});
    s.texts.push_back({p.x0 - 8, p.y_of(v) + 5, number(v), 13, kGreyText, 2});
  }
  // Time axis: grid lines and labels in seconds.
  const double tstep = tick_step(seconds, 12);
  for (double t = 0; t <= seconds + 1e-9; t += tstep) {
    const double x = p.x_of(t * fps);
    s.lines.push_back({x, p.y0, x, p.y1, kGrid, 1});
    s.lines.push_back({x, p.y1, x, p.y1 + 5, kBlack, 1});
    s.texts.push_back({x, p.y1 + 20, number(t), 13, kGreyText, 1});
  }
  if (red_bars) {
    // One bar per beat frame (the tallest per pixel column when frames outnumber columns).
    std::vector<std::pair<double, double>> bars;
    for (size_t i = 0; i < red.size(); ++i) {
      if (!(red[i] > 0)) continue;
      const double x = std::round(p.x_of(double(i)));
      if (!bars.empty() && bars.back().first == x) bars.back().second = std::max(bars.back().second, double(red[i]));
      else bars.emplace_back(x, red[i]);
    }
    for (auto [x, v] : bars) s.lines.push_back({x, p.y_of(std::max(0.0, p.lo)), x, p.y_of(v), kRed, 2});
  } else {
    s.polylines.push_back({curve_points(p, red), kRed, 2});
  }
  s.polylines.push_back({curve_points(p, blue), kBlue, 2});
  // Downbeats: dark marks along the panel's top edge, over the bars.
  for (double t : downbeats_s) {
    const double x = std::round(p.x_of(t * fps));
    if (x < p.x0 - 0.5 || x > p.x1 + 0.5) continue;
    s.lines.push_back({x, p.y0, x, p.y0 + 14, kDownbeat, 4});
  }
  // The axes over the grid.
  s.lines.push_back({p.x0, p.y1, p.x1, p.y1, kBlack, 1});
  s.lines.push_back({p.x0, p.y0, p.x0, p.y1, kBlack, 1});
}

// The value range of a panel: its data, with 0 included.
std::pair<double, double> value_range(const std::vector<float>& a, const std::vector<float>& b) {
  double lo = 0, hi = 0;
  for (const auto* v : {&a, &b})
    for (float x : *v)
      if (std::isfinite(x)) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
  if (hi - lo < 1e-6) hi = lo + 1;
  return {lo, hi};
}

void add_legend(Scene& s, double x, double y, const std::vector<std::pair<Rgb, std::string>>& entries) {
  for (const auto& [c, label] : entries) {
    s.lines.push_back({x, y - 5, x + 28, y - 5, c, 4});
    s.texts.push_back({x + 36, y, label, 14, kBlack, 0});
    y += 24;
  }
}

Scene layout_plot(const FeaturePlot& f) {
  Scene s;
  s.w = 1600, s.h = 800;
  const double left = 70, right = 1230, fps = f.fps > 0 ? f.fps : 30;
  const size_t n = std::max({f.asc_beat.size(), f.mc_stop.size(), f.asc_intensity.size(), f.mc_intensity.size(), size_t(2)});
  s.texts.push_back({left, 34, f.title, 22, kBlack, 0});
  auto [blo, bhi] = value_range(f.asc_beat, f.mc_stop);
  auto [ilo, ihi] = value_range(f.asc_intensity, f.mc_intensity);
  const Panel top{left, 80, right, 360, blo, bhi, n}, bottom{left, 440, right, 720, ilo, ihi, n};
  add_panel(s, top, fps, "Beats: the music's beat feature against the dance's keyframes", f.asc_beat, f.mc_stop, true,
            f.downbeats_s);
  add_panel(s, bottom, fps, "Intensity: the music's energy against the dance's, on Eq. 12's scale", f.asc_intensity,
            f.mc_intensity, false, {});
  s.texts.push_back({(left + right) / 2, 772, "time (s)", 15, kBlack, 1});
  const double lx = 1265;
  add_legend(s, lx, top.y0 + 14,
             {{kRed, "ASC_beat (music, per beat)"}, {kBlue, "MC_stop (motion keyframes)"}, {kDownbeat, "downbeat (bar start)"}});
  add_legend(s, lx, bottom.y0 + 14, {{kRed, "ASC_intensity (energy target)"}, {kBlue, "MC_intensity (motion)"}});
  if (!f.figures.empty()) {
    const double y0 = top.y0 + 100, y1 = y0 + 30 + 20.0 * double(f.figures.size());
    s.boxes.push_back({lx - 10, y0, s.w - 12.0, y1, kBoxFill});
    s.texts.push_back({lx, y0 + 22, "Quality", 15, kBlack, 0});
    for (size_t i = 0; i < f.figures.size(); ++i) s.texts.push_back({lx, y0 + 44 + 20.0 * double(i), f.figures[i], 13, kGreyText, 0});
  }
  return s;
}

// The raster backend: lines and boxes into the pixels, then the text through OpenImageIO.
struct Canvas {
  int w, h;
  std::vector<unsigned char> px;
  Canvas(int w_, int h_) : w(w_), h(h_), px(static_cast<size_t>(w_) * h_ * 3, 255) {}
  void set(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    unsigned char* p = &px[(static_cast<size_t>(y) * w + x) * 3];
    p[0] = c.r, p[1] = c.g, p[2] = c.b;
  }
  void box(const Scene::Box& b) {
    for (int y = int(std::lround(b.y0)); y < int(std::lround(b.y1)); ++y)
      for (int x = int(std::lround(b.x0)); x < int(std::lround(b.x1)); ++x) set(x, y, b.c);
  }
  // A line `width` pixels wide (across its main direction).
  void line(double x0, double y0, double x1, double y1, Rgb c, double width) {
    const bool steep = std::abs(y1 - y0) > std::abs(x1 - x0);
    const int n = static_cast<int>(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
    const int wpx = std::max(1, static_cast<int>(std::lround(width)));
    for (int i = 0; i <= n; ++i) {
      const double t = double(i) / n;
      const int x = static_cast<int>(std::lround(x0 + (x1 - x0) * t)), y = static_cast<int>(std::lround(y0 + (y1 - y0) * t));
      for (int k = 0; k < wpx; ++k) steep ? set(x + k - wpx / 2, y, c) : set(x, y + k - wpx / 2, c);
    }
  }
};

std::vector<unsigned char> rasterize(const Scene& s) {
  Canvas c(s.w, s.h);
  for (const auto& b : s.boxes) c.box(b);
  for (const auto& l : s.lines) c.line(l.x0, l.y0, l.x1, l.y1, l.c, l.width);
  for (const auto& p : s.polylines)
    for (size_t i = 1; i < p.pts.size(); ++i) c.line(p.pts[i - 1].first, p.pts[i - 1].second, p.pts[i].first, p.pts[i].second, p.c, p.width);
  // The text: DejaVu Sans (Debian's fonts-dejavu-core), rendered by OpenImageIO with FreeType.
  static const char* kFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  std::error_code ec;
  if (!s.texts.empty() && !std::filesystem::exists(kFont, ec))
    throw output_error(std::string("the plot's font ") + kFont + " is missing (Debian package fonts-dejavu-core)");
  const DgOiioDrawText draw = oiio_module().draw_text;
  for (const auto& t : s.texts) {
    const unsigned char col[3] = {t.c.r, t.c.g, t.c.b};
    char error[512] = "";
    if (!draw(c.px.data(), c.w, c.h, int(std::lround(t.x)), int(std::lround(t.y)), t.s.c_str(), t.size, col, t.align, kFont,
              error, sizeof error))
      throw output_error(std::string("the plot's text: ") + error);
  }
  return std::move(c.px);
}

std::string xml_escaped(const std::string& s) {
  std::string out;
  for (char ch : s) {
    if (ch == '&') out += "&amp;";
    else if (ch == '<') out += "&lt;";
    else if (ch == '>') out += "&gt;";
    else if (ch == '"') out += "&quot;";
    else out += ch;
  }
  return out;
}

std::string svg_of(const Scene& s) {
  std::string out;
  char buf[256];
  auto rgb = [](Rgb c) {
    char b[32];
    std::snprintf(b, sizeof b, "rgb(%d,%d,%d)", c.r, c.g, c.b);
    return std::string(b);
  };
  std::snprintf(buf, sizeof buf,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" "
                "font-family=\"DejaVu Sans, Verdana, sans-serif\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
                s.w, s.h, s.w, s.h);
  out += buf;
  for (const auto& b : s.boxes) {
    std::snprintf(buf, sizeof buf, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"%s\"/>\n", b.x0, b.y0,
                  b.x1 - b.x0, b.y1 - b.y0, rgb(b.c).c_str());
    out += buf;
  }
  for (const auto& l : s.lines) {
    std::snprintf(buf, sizeof buf, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"%g\"/>\n",
                  l.x0, l.y0, l.x1, l.y1, rgb(l.c).c_str(), l.width);
    out += buf;
  }
  for (const auto& p : s.polylines) {
    out += "<polyline fill=\"none\" stroke=\"" + rgb(p.c) + "\" stroke-width=\"" + number(p.width) +
           "\" stroke-linejoin=\"round\" points=\"";
    for (const auto& [x, y] : p.pts) {
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", x, y);
      out += buf;
    }
    out += "\"/>\n";
  }
  for (const auto& t : s.texts) {
    static const char* anchor[3] = {"start", "middle", "end"};
    std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"%d\" text-anchor=\"%s\" fill=\"%s\">", t.x, t.y,
                  t.size, anchor[std::clamp(t.align, 0, 2)], rgb(t.c).c_str());
    out += buf + xml_escaped(t.s) + "</text>\n";
  }
  out += "</svg>\n";
  return out;
}

bool is_svg(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext == ".svg";
}

}  // namespace

void write_feature_plot(const std::string& path, const FeaturePlot& plot) {
  const Scene scene = layout_plot(plot);
  if (is_svg(path)) {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    std::error_code ec;
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      throw output_error(path + ": folder " + parent.string() + " does not exist");
    write_file_atomic(path, svg_of(scene));
    return;
  }
  write_image(path, scene.w, scene.h, rasterize(scene).data());
}

}  // namespace dg
