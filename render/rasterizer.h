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

struct CameraPath {
  std::vector<glm::dvec3> eye, target;
  double vertical_fov = 0.7;  // radians
};
// Positions the camera for every frame so that the dancer is always inside the image.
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
