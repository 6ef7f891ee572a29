#include "render/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "host/util/error.h"
#include "host/util/signal.h"

namespace dg {

const std::vector<ParamDecl<RenderOptions>>& RenderOptions::params() {
  static const std::vector<ParamDecl<RenderOptions>> table = {
      {"width", "px", 64, 7680, &RenderOptions::width, "video width (even: 4:2:0 chroma)", {}, kEven},
      {"height", "px", 64, 4320, &RenderOptions::height, "video height (even: 4:2:0 chroma)", {}, kEven},
      {"camera-smooth", "s", 0.0, 10.0, &RenderOptions::camera_smooth, "Gaussian smoothing of the camera path"},
  };
  return table;
}

glm::vec3 parse_color(const std::string& s, const std::string& option) {
  glm::vec3 c;
  if (s.size() == 7 && s[0] == '#') {
    char* end = nullptr;
    const long v = std::strtol(s.c_str() + 1, &end, 16);
    if (*end == '\0') return glm::vec3((v >> 16) & 255, (v >> 8) & 255, v & 255) / 255.0f;
  } else if (std::sscanf(s.c_str(), "%f,%f,%f", &c.x, &c.y, &c.z) == 3 && c.x >= 0 && c.x <= 1 && c.y >= 0 &&
             c.y <= 1 && c.z >= 0 && c.z <= 1) {
    return c;
  }
  throw usage_error("--" + option + ": '" + s + "' is not a colour (#rrggbb or r,g,b in 0..1)");
}

double floor_height(const PoseView& frames) {
  double lo = 1e30;
  for (size_t i = 0; i < frames.size(); ++i)
    for (int k : {kLAnkle, kRAnkle, kLToe, kRToe}) lo = std::min(lo, frames[i][k].y);
  return frames.empty() ? 0.0 : lo - 0.03;  // the foot joints sit a little above the sole
}

CameraPlan::CameraPlan(const PoseView& frames, const RenderOptions& o, size_t block)
    : frames_(frames), opt_(o), block_(std::max<size_t>(1, block)), floor_y_(floor_height(frames)) {}

const CameraView& CameraPlan::operator()(size_t i) {
  const size_t b = i / block_;
  if (static_cast<int64_t>(b) != planned_) plan_block(b);
  return views_[i - b * block_];
}

void CameraPlan::plan_block(size_t b) {
  const PoseView& frames = frames_;
  const auto n = static_cast<int64_t>(frames.size());
  const int64_t a = static_cast<int64_t>(b * block_), e = std::min(n, a + static_cast<int64_t>(block_));
  const double sigma = opt_.camera_smooth * opt_.fps;
  const int r = gaussian_radius(sigma);
  const int win = static_cast<int>(2 * sigma) + 1;
  // What each stage needs for frames [a, e): the smoothed distance [a, e) reads the max filter's
  // [d0, d1), which reads each frame's need [t0, t1), which reads the smoothed target there, which
  // reads the raw target [x0, x1).
  const int64_t d0 = std::max<int64_t>(0, a - r), d1 = std::min(n, e + r);
  const int64_t t0 = std::max<int64_t>(0, d0 - win), t1 = std::min(n, d1 + win);
  const int64_t x0 = std::max<int64_t>(0, t0 - r), x1 = std::min(n, t1 + r);
  std::vector<double> tx(x1 - x0), tz(x1 - x0), ty(x1 - x0);
  for (int64_t i = x0; i < x1; ++i) {
    const auto& j = frames[i];
    double lo = 1e30, hi = -1e30;
    for (auto& p : j) lo = std::min(lo, p.y), hi = std::max(hi, p.y);
    tx[i - x0] = j[kHips].x;
    tz[i - x0] = j[kHips].z;
    ty[i - x0] = 0.5 * (std::min(lo, floor_y_) + hi);
  }
  const std::vector<double> sx = gaussian_smooth_window(tx, x0, n, t0, t1, sigma);
  const std::vector<double> sz = gaussian_smooth_window(tz, x0, n, t0, t1, sigma);
  const std::vector<double> sy = gaussian_smooth_window(ty, x0, n, t0, t1, sigma);
  const double aspect = double(opt_.width) / opt_.height;
  const double tan_v = std::tan(vertical_fov() / 2), tan_h = tan_v * aspect;
  std::vector<double> need(t1 - t0);
  for (int64_t i = t0; i < t1; ++i) {
    // The dancer's farthest joint from the smoothed target must stay inside the frustum.
    const glm::dvec3 c(sx[i - t0], sy[i - t0], sz[i - t0]);
    double dr = 0;
    for (auto& p : frames[i]) {
      const glm::dvec3 d = p - c;
      dr = std::max({dr, std::abs(d.x) / tan_h, std::abs(d.y) / tan_v});
    }
    dr = std::max(dr, (c.y - floor_y_) / tan_v);
    need[i - t0] = 1.1 * dr + 0.4;
  }
  // Max filter then smoothing keeps the distance above what each frame needs without jitter.
  std::vector<double> dist(d1 - d0);
  for (int64_t i = d0; i < d1; ++i) {
    double m = 0;
    for (int k = -win; k <= win; ++k) {
      const int64_t u = i + k;
      if (u >= 0 && u < n) m = std::max(m, need[u - t0]);
    }
    dist[i - d0] = m;
  }
  const std::vector<double> sd = gaussian_smooth_window(dist, d0, n, a, e, sigma);
  views_.resize(e - a);
  for (int64_t i = a; i < e; ++i) {
    const double d = std::max(sd[i - a], need[i - t0]);
    CameraView& v = views_[i - a];
    v.target = {sx[i - t0], sy[i - t0], sz[i - t0]};
    v.eye = v.target + glm::dvec3(0.25 * d, 0.35 * d, 0.95 * d) * (1.0 / std::sqrt(0.25 * 0.25 + 0.35 * 0.35 + 0.95 * 0.95));
  }
  planned_ = static_cast<int64_t>(b);
}

CameraPath plan_camera(const PoseView& frames, const RenderOptions& o) {
  CameraPath cam;
  CameraPlan plan(frames, o);
  cam.vertical_fov = plan.vertical_fov();
  for (size_t i = 0; i < frames.size(); ++i) {
    cam.eye.push_back(plan(i).eye);
    cam.target.push_back(plan(i).target);
  }
  return cam;
}

Rasterizer::Rasterizer(RenderOptions options) : opt_(std::move(options)) {}

namespace {

struct Capsule {
  glm::vec3 a, b;
  float r;
  glm::vec3 color;
  // screen bounds
  int x0, y0, x1, y1;
  glm::vec2 sa{0}, sb{0};  // projected end points (pixels)
  float sr = 0;            // projected radius (pixels), conservative
};

// The camera's basis and the per-frame constants every stage reads.
struct View {
  int W, H;
  glm::vec3 eye, fwd, right, up;
  float tan_v, tan_h, floor_y, pix;
  glm::vec3 light;
};

View make_view(int W, int H, const glm::dvec3& eye_d, const glm::dvec3& target_d, double fov, double floor_y_d) {
  View v;
  v.W = W, v.H = H;
  v.eye = glm::vec3(eye_d);
  const glm::vec3 target(target_d);
  v.fwd = glm::normalize(target - v.eye);
  v.right = glm::normalize(glm::cross(v.fwd, glm::vec3(0, 1, 0)));
  v.up = glm::cross(v.right, v.fwd);
  v.tan_v = std::tan(float(fov) / 2), v.tan_h = v.tan_v * float(W) / H;
  v.floor_y = float(floor_y_d);
  v.pix = 2.0f * v.tan_v / H;  // angular size of a pixel
  v.light = glm::normalize(glm::vec3(0.4f, 0.9f, 0.5f));
  return v;
}

glm::vec3 color_of(const RenderOptions& o, int joint) {
  if ((joint >= kLShoulder && joint <= kLWrist) || (joint >= kLThigh && joint <= kLToe)) return o.left;
  if ((joint >= kRShoulder && joint <= kRWrist) || (joint >= kRThigh && joint <= kRToe)) return o.right;
  return o.body;
}

// Primitives: a capsule per link, spheres for the joints and the head.
std::vector<Capsule> build_primitives(const Pose& J, const RenderOptions& o) {
  std::vector<Capsule> caps;
  for (int l = 0; l < kLinks; ++l) {
    const int a = kModelLinks[l].from, b = kModelLinks[l].to;
    caps.push_back({glm::vec3(J[a]), glm::vec3(J[b]), kModelLinkRadius[l], color_of(o, b), 0, 0, 0, 0});
  }
  const glm::vec3 neck(J[kNeck]), head(J[kHead]);
  glm::vec3 dir = head - neck;
  const float L = glm::length(dir);
  dir = L > 1e-6f ? dir / L : glm::vec3(0, 1, 0);
  caps.push_back({head + dir * 0.08f, head + dir * 0.08f, 0.11f, o.body, 0, 0, 0, 0});
  for (int k : {kLElbow, kRElbow, kLKnee, kRKnee, kLWrist, kRWrist, kLShoulder, kRShoulder})
    caps.push_back({glm::vec3(J[k]), glm::vec3(J[k]), k == kLWrist || k == kRWrist ? 0.05f : 0.058f, color_of(o, k), 0, 0, 0, 0});
  return caps;
}

// Screen bounds of each primitive (conservative: the bounding sphere of the capsule).
void project_primitives(std::vector<Capsule>& caps, const View& v) {
  auto project = [&](const glm::vec3& p, float& sx, float& sy, float& depth) {
    const glm::vec3 d = p - v.eye;
    depth = glm::dot(d, v.fwd);
    sx = (glm::dot(d, v.right) / depth / v.tan_h * 0.5f + 0.5f) * v.W;
    sy = (0.5f - glm::dot(d, v.up) / depth / v.tan_v * 0.5f) * v.H;
  };
  for (auto& c : caps) {
    float ax, ay, ad, bx, by, bd;
    project(c.a, ax, ay, ad);
    project(c.b, bx, by, bd);
    const float near_depth = std::min(ad, bd) - c.r;
    if (near_depth < 0.05f) {
      c.x0 = c.y0 = 1;
      c.x1 = c.y1 = 0;
      continue;
    }
    c.sa = {ax, ay};
    c.sb = {bx, by};
    c.sr = c.r / near_depth / v.tan_v * 0.5f * v.H + 1.5f;
    c.x0 = std::max(0, int(std::min(ax, bx) - c.sr));
    c.x1 = std::min(v.W - 1, int(std::max(ax, bx) + c.sr));
    c.y0 = std::max(0, int(std::min(ay, by) - c.sr));
    c.y1 = std::min(v.H - 1, int(std::max(ay, by) + c.sr));
  }
}

// Contact shadow: a soft footprint of the links on the floor, baked once per frame into a small
// grid and looked up bilinearly (per-pixel evaluation would dominate the frame).
constexpr int kShadowGrid = 64;
struct ShadowGrid {
  glm::vec2 smin, smax, cell;
  std::vector<float> grid;  // kShadowGrid^2; its border cells are zero
};

ShadowGrid bake_contact_shadow(const Pose& J, float floor_y) {
  ShadowGrid sg;
  sg.smin = glm::vec2(1e9f), sg.smax = glm::vec2(-1e9f);
  for (auto& p : J) {
    sg.smin = glm::min(sg.smin, glm::vec2(p.x, p.z));
    sg.smax = glm::max(sg.smax, glm::vec2(p.x, p.z));
  }
  sg.smin -= glm::vec2(0.8f);
  sg.smax += glm::vec2(0.8f);
  sg.cell = (sg.smax - sg.smin) / float(kShadowGrid - 1);
  sg.grid.assign(kShadowGrid * kShadowGrid, 0.0f);
  const glm::vec2 smin = sg.smin, cell = sg.cell;
  float* grid = sg.grid.data();
#pragma omp parallel for schedule(static)
  for (int gz = 0; gz < kShadowGrid; ++gz)
    for (int gx = 0; gx < kShadowGrid; ++gx) {
      const glm::vec2 q2 = smin + cell * glm::vec2(gx, gz);
      float shadow = 0;
      for (int l = 0; l < kLinks; ++l) {
        const glm::vec3 a(J[kModelLinks[l].from]), b(J[kModelLinks[l].to]);
        const glm::vec2 a2(a.x, a.z), b2(b.x, b.z);
        const glm::vec2 ab = b2 - a2;
        const float h = std::clamp(glm::dot(q2 - a2, ab) / std::max(glm::dot(ab, ab), 1e-8f), 0.0f, 1.0f);
        const glm::vec2 d = q2 - a2 - h * ab;
        const float height = std::max(0.0f, a.y + h * (b.y - a.y) - floor_y);
        const float spread = 0.10f + 0.25f * std::min(height, 2.0f);  // at most 0.6 m < the 0.8 m margin
        const float u = std::max(0.0f, 1.0f - glm::dot(d, d) / (spread * spread));
        shadow += u * u * 0.45f / (1.0f + 1.5f * height);
      }
      grid[gz * kShadowGrid + gx] = std::min(shadow, 0.6f);
    }
  return sg;
}

// Tile lists: a primitive joins a 16x16 tile when its projected capsule (2-D segment and radius)
// comes within the tile's half diagonal of the tile's centre.
constexpr int kTile = 16;
struct TileBins {
  int tiles_x = 0, tiles_y = 0;
  std::vector<std::vector<int>> list;  // primitive indices per tile
};

TileBins bin_tiles(const std::vector<Capsule>& caps, int W, int H) {
  TileBins bins;
  bins.tiles_x = (W + kTile - 1) / kTile, bins.tiles_y = (H + kTile - 1) / kTile;
  bins.list.resize(static_cast<size_t>(bins.tiles_x) * bins.tiles_y);
  for (int i = 0; i < static_cast<int>(caps.size()); ++i) {
    const Capsule& c = caps[i];
    if (c.x1 < c.x0) continue;
    const glm::vec2 ab = c.sb - c.sa;
    for (int ty = c.y0 / kTile; ty <= c.y1 / kTile; ++ty)
      for (int tx = c.x0 / kTile; tx <= c.x1 / kTile; ++tx) {
        const glm::vec2 centre((tx + 0.5f) * kTile, (ty + 0.5f) * kTile);
        const float h = std::clamp(glm::dot(centre - c.sa, ab) / std::max(glm::dot(ab, ab), 1e-6f), 0.0f, 1.0f);
        if (glm::length(centre - c.sa - h * ab) <= c.sr + 0.7072f * kTile) bins.list[ty * bins.tiles_x + tx].push_back(i);
      }
  }
  return bins;
}

// One row's linear colour, in plain float arrays the compiler vectorises. The row stages below
// are always inlined into the row loop: so the compiler contracts and vectorises their arithmetic
// as it did when they were one function, and the frames stay bit-identical.
struct RowColour {
  std::vector<float> r, g, b;
  explicit RowColour(int W) : r(W), g(W), b(W) {}
};

// The checkered floor along a row whose ray height slope is rdy (< 0), with the contact shadow.
// With the unnormalised ray fwd + vx*right + vy*up and `right` horizontal, the slope is constant
// along the row: the floor point is linear in vx, and the checker's filter width and the fog are
// constant.
[[gnu::always_inline]] inline void shade_floor_row(const View& v, const RenderOptions& o, const ShadowGrid& sg, float vy, float rdy, RowColour& row) {
  const int W = v.W;
  const float tan_h = v.tan_h;
  const float tu = (v.floor_y - v.eye.y) / rdy;
  const glm::vec3 q0 = v.eye + tu * (v.fwd + vy * v.up);
  const glm::vec3 dq = tu * v.right;
  const float row_len = glm::length(v.fwd + vy * v.up);
  const float t_row = tu * row_len;
  const float w = std::max(t_row * (v.pix / row_len) / std::max(std::abs(rdy / row_len), 0.05f) / 0.5f, 1e-3f);
  const float inv_w = 1.0f / w;
  const float fog = 1.0f / (1.0f + t_row * 0.04f);
  const float sx = 2.0f * tan_h / W;
  const glm::vec3 fa = o.floor_a * fog, fb = o.floor_b * fog, sky = o.sky_bottom * (1.0f - fog);
  // Plain restrict pointers and scalars: this loop must vectorise (it is most of the frame).
  float* __restrict pr = row.r.data();
  float* __restrict pg = row.g.data();
  float* __restrict pb = row.b.data();
  const float q0x = q0.x, q0z = q0.z, dqx = dq.x, dqz = dq.z, hw = 0.5f * w;
  const float fbx = fb.x, fby = fb.y, fbz = fb.z, dax = fa.x - fb.x, day = fa.y - fb.y, daz = fa.z - fb.z;
  const float skx = sky.x, sky_ = sky.y, skz = sky.z;
  for (int x = 0; x < W; ++x) {
    const float vx = (x + 0.5f) * sx - tan_h;
    const float qx = 2.0f * (q0x + vx * dqx), qz = 2.0f * (q0z + vx * dqz);
    // A checker box-filtered over the pixel footprint w (in tile units): the integral of the
    // square wave over [q - w/2, q + w/2] along each axis.
    const float ax0 = (qx - hw) * 0.5f, ax1 = (qx + hw) * 0.5f;
    const float az0 = (qz - hw) * 0.5f, az1 = (qz + hw) * 0.5f;
    const float ix = 2.0f * (std::abs(ax0 - std::floor(ax0) - 0.5f) - std::abs(ax1 - std::floor(ax1) - 0.5f)) * inv_w;
    const float iz = 2.0f * (std::abs(az0 - std::floor(az0) - 0.5f) - std::abs(az1 - std::floor(az1) - 0.5f)) * inv_w;
    const float ch = 0.5f - 0.5f * ix * iz;
    pr[x] = fbx + dax * ch + skx;
    pg[x] = fby + day * ch + sky_;
    pb[x] = fbz + daz * ch + skz;
  }
  // The contact shadow, over the part of the row inside its footprint: the floor point is
  // linear in x, so the footprint is one interval of x, found by clipping.
  double xa = 0, xb = W;
  for (int axis = 0; axis < 2; ++axis) {
    const double q0a = axis ? q0.z : q0.x, dqa = axis ? dq.z : dq.x;
    const double lo = axis ? sg.smin.y : sg.smin.x, hi = axis ? sg.smax.y : sg.smax.x;
    // q(x) = q0a + ((x + 0.5) * sx - tan_h) * dqa
    const double c0 = q0a + (0.5 * sx - tan_h) * dqa, c1 = sx * dqa;
    if (std::abs(c1) < 1e-12) {
      if (c0 <= lo || c0 >= hi) xb = xa;
      continue;
    }
    double u = (lo - c0) / c1, vv = (hi - c0) / c1;
    if (u > vv) std::swap(u, vv);
    xa = std::max(xa, std::floor(u));
    xb = std::min(xb, std::ceil(vv) + 1);
  }
  // The grid's border cells are zero (the footprint's spread stays inside its margin), so
  // clamping to the grid is exact and the loop has no branches: it vectorises with gathers.
  const float* __restrict grid = sg.grid.data();
  const float inv_cx = 1.0f / sg.cell.x, inv_cz = 1.0f / sg.cell.y, lim = kShadowGrid - 1.001f;
  const float gx0 = (q0.x - sg.smin.x) * inv_cx, gz0 = (q0.z - sg.smin.y) * inv_cz, gdx = dq.x * inv_cx, gdz = dq.z * inv_cz;
  const int x_end = static_cast<int>(std::min<double>(W, xb));
  for (int x = static_cast<int>(std::max(0.0, xa)); x < x_end; ++x) {
    const float vx = (x + 0.5f) * sx - tan_h;
    const float fx = std::min(std::max(gx0 + vx * gdx, 0.0f), lim), fz = std::min(std::max(gz0 + vx * gdz, 0.0f), lim);
    const int ix = static_cast<int>(fx), iz = static_cast<int>(fz);
    const float wx = fx - ix, wz = fz - iz;
    const int at = iz * kShadowGrid + ix;
    const float g = (grid[at] * (1 - wx) + grid[at + 1] * wx) * (1 - wz) +
                    (grid[at + kShadowGrid] * (1 - wx) + grid[at + kShadowGrid + 1] * wx) * wz;
    const float k = 1.0f - g * fog;
    pr[x] *= k, pg[x] *= k, pb[x] *= k;
  }
}

[[gnu::always_inline]] inline void shade_sky_row(const View& v, const RenderOptions& o, float vy, float rdy, RowColour& row) {
  const float row_len = glm::length(v.fwd + vy * v.up);
  const glm::vec3 sky = glm::mix(o.sky_bottom, o.sky_top, std::clamp(rdy / row_len * 2.0f, 0.0f, 1.0f));
  std::fill(row.r.begin(), row.r.end(), sky.x);
  std::fill(row.g.begin(), row.g.end(), sky.y);
  std::fill(row.b.begin(), row.b.end(), sky.z);
}

// The primitives over one tile's 16-pixel span of row y: every capsule of the tile is tested
// against the whole span in branch-free float arrays the compiler vectorises, keeping the
// nearest hit and the nearest solid hit; then they are composited over the row.
[[gnu::always_inline]] inline void shade_span(const View& v, const std::vector<Capsule>& caps, const std::vector<int>& list, int xs, int y, float vy,
                RowColour& row) {
  const int W = v.W;
  const glm::vec3 fwd = v.fwd, right = v.right, up = v.up, eye = v.eye, light = v.light;
  const float tan_h = v.tan_h, pix = v.pix;
  const int n = std::min(W, xs + kTile) - xs;
  alignas(64) float rx[kTile], ry[kTile], rz[kTile], pixw[kTile];
  alignas(64) float fd[kTile], fa[kTile], fr[kTile], fg[kTile], fb[kTile];
  alignas(64) float sd[kTile], sr_[kTile], sg_[kTile], sb_[kTile];
#pragma omp simd
  for (int k = 0; k < kTile; ++k) {
    const float vx = (2.0f * (xs + k + 0.5f) / W - 1.0f) * tan_h;
    const float dx = fwd.x + vx * right.x + vy * up.x, dy = fwd.y + vx * right.y + vy * up.y,
                dz = fwd.z + vx * right.z + vy * up.z;
    const float inv = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
    rx[k] = dx * inv, ry[k] = dy * inv, rz[k] = dz * inv;
    pixw[k] = pix * inv;
    fd[k] = sd[k] = 1e30f;
    fa[k] = fr[k] = fg[k] = fb[k] = sr_[k] = sg_[k] = sb_[k] = 0.0f;
  }
  const glm::vec2 span_mid(xs + 0.5f * n, y + 0.5f);
  for (int i : list) {
    const Capsule& c = caps[i];
    // Cheap 2-D rejection of the whole span against the projected capsule.
    {
      const glm::vec2 sab = c.sb - c.sa;
      const float hh = std::clamp(glm::dot(span_mid - c.sa, sab) / std::max(glm::dot(sab, sab), 1e-6f), 0.0f, 1.0f);
      const glm::vec2 dd = span_mid - c.sa - hh * sab;
      const float reach = c.sr + 1.5f + 0.5f * n;
      if (glm::dot(dd, dd) > reach * reach) continue;
    }
    const glm::vec3 ba = c.b - c.a, oa = eye - c.a;
    const float baba = glm::dot(ba, ba), baoa = glm::dot(ba, oa);
    const bool point = baba < 1e-10f;  // a sphere
    const float inv_baba = point ? 0.0f : 1.0f / baba, r = c.r, r2 = c.r * c.r;
    const float bax = ba.x, bay = ba.y, baz = ba.z;
    const float ox = oa.x, oy = oa.y, oz = oa.z, lx = light.x, ly = light.y, lz = light.z;
    const float cr0 = c.color.x, cg0 = c.color.y, cb0 = c.color.z;
#pragma omp simd
    for (int k = 0; k < kTile; ++k) {
      const float dx = rx[k], dy = ry[k], dz = rz[k];
      // Closest approach of the ray to the segment: parameter h on the axis, tr on the ray.
      const float bard = bax * dx + bay * dy + baz * dz, rdoa = dx * ox + dy * oy + dz * oz;
      const float den = baba - bard * bard;
      const float t0 = den > 1e-8f ? (bard * baoa - baba * rdoa) / den : -rdoa;
      const float h = std::min(std::max((baoa + t0 * bard) * inv_baba, 0.0f), 1.0f);  // 0 for a sphere
      const float tr = h * bard - rdoa;
      // From the axis point to the ray's closest point.
      const float qx = ox + tr * dx - h * bax, qy = oy + tr * dy - h * bay, qz = oz + tr * dz - h * baz;
      const float dist = std::sqrt(qx * qx + qy * qy + qz * qz);
      const float alpha = std::min(std::max(0.5f + (r - dist) / (pixw[k] * tr), 0.0f), 1.0f);
      // Surface point: the ray's entry when it hits, else the silhouette point.
      const float back = dist < r ? std::sqrt(r2 - dist * dist) : 0.0f;
      const float depth = tr - back;
      float nx = qx - back * dx, ny = qy - back * dy, nz = qz - back * dz;
      const float nl = std::sqrt(nx * nx + ny * ny + nz * nz);
      const bool flat = nl <= 1e-6f;
      const float inv_nl = flat ? 0.0f : 1.0f / nl;
      nx = flat ? -dx : nx * inv_nl, ny = flat ? -dy : ny * inv_nl, nz = flat ? -dz : nz * inv_nl;
      const float diff = std::max(0.0f, nx * lx + ny * ly + nz * lz);
      const float rim0 = 1.0f - std::max(0.0f, -(nx * dx + ny * dy + nz * dz));
      const float shade = 0.30f + 0.70f * diff, rim = 0.25f * rim0 * rim0 * rim0;
      const float pr = cr0 * shade + rim, pg = cg0 * shade + rim, pb = cb0 * shade + rim;
      // Branch-free selects, each on a single comparison (GCC 12 does not vectorise the loop
      // when selects combine masks): a pixel the capsule misses gets an infinite depth.
      const float cand = (tr > 0 ? alpha : 0.0f) > 0 ? depth : 1e30f;
      const float cand_solid = alpha >= 1 ? cand : 1e30f;
      const bool solid = cand_solid < sd[k];
      sd[k] = solid ? cand_solid : sd[k];
      sr_[k] = solid ? pr : sr_[k], sg_[k] = solid ? pg : sg_[k], sb_[k] = solid ? pb : sb_[k];
      const bool front = cand < fd[k];
      fd[k] = front ? cand : fd[k];
      fa[k] = front ? alpha : fa[k];
      fr[k] = front ? pr : fr[k], fg[k] = front ? pg : fg[k], fb[k] = front ? pb : fb[k];
    }
  }
  for (int k = 0; k < n; ++k) {
    if (fa[k] <= 0) continue;
    const int x = xs + k;
    const bool has_solid = sd[k] < 1e29f;
    glm::vec3 behind = has_solid && sd[k] > fd[k] + 1e-4f ? glm::vec3(sr_[k], sg_[k], sb_[k]) : glm::vec3(row.r[x], row.g[x], row.b[x]);
    if (has_solid && fa[k] >= 1) behind = glm::vec3(fr[k], fg[k], fb[k]);
    const glm::vec3 out = glm::mix(behind, glm::vec3(fr[k], fg[k], fb[k]), fa[k]);
    row.r[x] = out.x, row.g[x] = out.y, row.b[x] = out.z;
  }
}

// Display encoding: gamma 2 (a square root), vectorised.
[[gnu::always_inline]] inline void encode_row(const RowColour& row, int W, unsigned char* __restrict out) {
  const float* __restrict sr = row.r.data();
  const float* __restrict sg = row.g.data();
  const float* __restrict sb = row.b.data();
  const size_t wn = static_cast<size_t>(W);  // a local bound: the byte stores could alias a shared one
  for (size_t x = 0; x < wn; ++x) {
    out[3 * x + 0] = static_cast<unsigned char>(std::sqrt(std::min(std::max(sr[x], 0.0f), 1.0f)) * 255.0f + 0.5f);
    out[3 * x + 1] = static_cast<unsigned char>(std::sqrt(std::min(std::max(sg[x], 0.0f), 1.0f)) * 255.0f + 0.5f);
    out[3 * x + 2] = static_cast<unsigned char>(std::sqrt(std::min(std::max(sb[x], 0.0f), 1.0f)) * 255.0f + 0.5f);
  }
}

}  // namespace

void Rasterizer::render(const Pose& joints, const glm::dvec3& eye, const glm::dvec3& target, double fov, double floor_y,
                        unsigned char* rgb) const {
  const View v = make_view(opt_.width, opt_.height, eye, target, fov, floor_y);
  std::vector<Capsule> caps = build_primitives(joints, opt_);
  project_primitives(caps, v);
  const ShadowGrid shadow = bake_contact_shadow(joints, v.floor_y);
  const TileBins bins = bin_tiles(caps, v.W, v.H);
  // Rows: the floor and sky for the whole row first, then the primitives over the tiles that
  // have any, then display encoding.
#pragma omp parallel
  {
    RowColour row(v.W);
#pragma omp for schedule(static, 8)
    for (int y = 0; y < v.H; ++y) {
      const float vy = (1.0f - 2.0f * (y + 0.5f) / v.H) * v.tan_v;
      const float rdy = v.fwd.y + vy * v.up.y;
      if (rdy < -1e-4f && v.eye.y > v.floor_y) shade_floor_row(v, opt_, shadow, vy, rdy, row);
      else shade_sky_row(v, opt_, vy, rdy, row);
      const int ty = y / kTile;
      for (int tx = 0; tx < bins.tiles_x; ++tx) {
        const std::vector<int>& list = bins.list[ty * bins.tiles_x + tx];
        if (!list.empty()) shade_span(v, caps, list, tx * kTile, y, vy, row);
      }
      encode_row(row, v.W, rgb + static_cast<size_t>(y) * v.W * 3);
    }
  }
}

}  // namespace dg
