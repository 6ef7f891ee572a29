// A multithreaded CPU renderer for the dancing skeleton: shaded capsules for the 17 links and
// spheres for the joints, a checkered floor with a soft contact shadow, analytic anti-aliasing
// of silhouettes and floor lines, nearest-hit depth per pixel. The camera frames the whole
// dance and follows the root along a zero-lag smoothed path (no jitter, nothing cut off).
#pragma once
#include <array>
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "host/motion/motion.h"
#include "host/util/params.h"

namespace dg {

struct RenderOptions {
  int width = 1280;
  int height = 720;
  double fps = 30;
  glm::vec3 sky_top{0.16f, 0.18f, 0.24f}, sky_bottom{0.42f, 0.45f, 0.52f};
  glm::vec3 floor_a{0.80f, 0.80f, 0.78f}, floor_b{0.55f, 0.57f, 0.60f};
  glm::vec3 body{0.95f, 0.55f, 0.20f};   // torso and head
  glm::vec3 left{0.25f, 0.55f, 0.95f};   // left limbs
  glm::vec3 right{0.95f, 0.30f, 0.35f};  // right limbs
  double camera_smooth = 0.6;  // s: Gaussian smoothing of the camera path
  static const std::vector<ParamDecl<RenderOptions>>& params();
};

// "R,G,B" in 0..1 or "#rrggbb"; throws dg::Error(Usage).
glm::vec3 parse_color(const std::string& s, const std::string& option);

struct CameraView {
  glm::dvec3 eye, target;
};

// The camera for each frame, so that the dancer is always inside the image: it looks at the
// root's smoothed path from a distance that keeps the farthest joint inside the frustum (a max
// filter over 2 sigma, then smoothed, so it never jitters). Planned a block of frames at a time as
// they are asked for, from the poses within the smoothings' reach of the block (2 r + w frames
// either side: two Gaussians of r = 3 sigma, one max filter of w = 2 sigma + 1), so a dance of any
// length holds one block's plan, and each frame's camera is, bit for bit, the one a plan of the
// whole dance gives it. The frames are read from the caller's thread.
class CameraPlan {
 public:
  CameraPlan(const PoseView& frames, const RenderOptions& options, size_t block = 256);
  const CameraView& operator()(size_t i);  // frame i's; fastest asked in order
  double vertical_fov() const { return 0.7; }  // radians
  double floor_y() const { return floor_y_; }

 private:
  void plan_block(size_t b);
  PoseView frames_;
  RenderOptions opt_;
  size_t block_;
  double floor_y_;
  int64_t planned_ = -1;  // the block in views_
  std::vector<CameraView> views_;
};

// Every frame's camera at once (a short dance, tests and benchmarks).
struct CameraPath {
  std::vector<glm::dvec3> eye, target;
  double vertical_fov = 0.7;  // radians
};
CameraPath plan_camera(const PoseView& frames, const RenderOptions& options);

class Rasterizer {
 public:
  explicit Rasterizer(RenderOptions options);
  // Renders one pose (world joint positions) into rgb (width*height*3 bytes). Thread-safe for
  // distinct buffers.
  void render(const Pose& joints, const glm::dvec3& eye, const glm::dvec3& target, double fov, double floor_y,
              unsigned char* rgb) const;
  const RenderOptions& options() const { return opt_; }

 private:
  RenderOptions opt_;
};

double floor_height(const PoseView& frames);  // lowest foot point over the dance

}  // namespace dg
