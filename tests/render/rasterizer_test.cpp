// Rendering and video: golden images of fixed poses, the MP4 checked with ffprobe, a real
// frame's content, and outputs that cannot be written or are interrupted.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "assets/demo_motion.h"
#include "host/util/error.h"
#include "host/motion/motion.h"
#include "host/synth/pose_sequence.h"
#include "render/plot.h"
#include "render/rasterizer.h"
#include "render/video.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

OutputFrame demo_pose(int clip, int frame) {
  auto lib = assets::make_demo_motion_library();
  MotionClip c = make_motion_clip(lib[clip].bvh, lib[clip].name, 0, MotionParams{});
  OutputFrame o;
  o.joints = c.poses[frame];
  o.body = c.frames[frame];
  return o;
}

// Golden images: the same pose from the front, the side and above, at 320x180. Regenerate with
// DANCEGRAPH_UPDATE_GOLDEN=1 after an intended change of the renderer, and look at them.
TEST(Render, GoldenImagesOfFixedPoses) {
  const OutputFrame pose = demo_pose(0, 30);  // wave: left arm on its way up
  RenderOptions ro;
  ro.width = 320;
  ro.height = 180;
  Rasterizer r(ro);
  const glm::dvec3 target(pose.joints[kHips].x, 0.9, pose.joints[kHips].z);
  struct View { const char* name; glm::dvec3 eye; };
  const View views[] = {{"front", target + glm::dvec3(0, 0.3, 4.0)}, {"side", target + glm::dvec3(4.0, 0.3, 0.01)},
                        {"above", target + glm::dvec3(0.01, 4.5, 0.5)}};
  const double floor_y = std::min(pose.joints[kLToe].y, pose.joints[kRToe].y) - 0.03;
  const bool update = std::getenv("DANCEGRAPH_UPDATE_GOLDEN") != nullptr;
  const std::string dir = test::temp_dir("golden");
  for (auto& v : views) {
    std::vector<unsigned char> rgb(320 * 180 * 3);
    r.render(pose.joints, v.eye, target, 0.7, floor_y, rgb.data());
    const std::string golden = std::string(DG_SOURCE_DIR) + "/tests/golden/" + v.name + ".png";
    if (update) {
      write_image(golden, 320, 180, rgb.data());
      continue;
    }
    const std::string got = dir + "/" + v.name + ".png";
    write_image(got, 320, 180, rgb.data());
    OIIO::ImageBuf a(got), b(golden);
    ASSERT_TRUE(b.read()) << "missing golden image " << golden;
    // Tolerance: compilers and instruction sets (-march=native) may round the shading differently
    // by a level or two of 255, and where two surfaces tie in depth or a silhouette's coverage
    // sits at exactly 1, a rounding can flip which one a pixel shows (1-2 pixels of 57,600 did
    // when the capsule pass was vectorised). A change of pose, camera or colour moves thousands
    // of pixels by far more.
    auto cmp = OIIO::ImageBufAlgo::compare(a, b, 0.02f, 0.02f);
    EXPECT_LE(cmp.nfail, 10u) << v.name << ": " << cmp.nfail << " pixels differ by more than 0.02 (max " << cmp.maxerror << ")";
    EXPECT_LT(cmp.meanerror, 0.002) << v.name;
  }
}

std::string ffprobe(const std::string& file, const std::string& entries) {
  std::string out;
  const std::string cmd = "ffprobe -v error -show_entries " + entries + " -of default=nw=1 " + file + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  pclose(f);
  return out;
}

double field(const std::string& text, const std::string& key, int occurrence = 0) {
  size_t pos = 0;
  for (int i = 0; i <= occurrence; ++i) {
    pos = text.find(key + "=", pos);
    if (pos == std::string::npos) return NAN;
    if (i < occurrence) pos += key.size();
  }
  return std::atof(text.c_str() + pos + key.size() + 1);
}

TEST(Render, DemoVideoPassesFfprobeAndShowsTheDancer) {
  if (std::system("command -v ffprobe > /dev/null") != 0) {
    if (test::in_ci()) FAIL() << "ffprobe missing";
    GTEST_SKIP() << "ffprobe not installed";
  }
  const std::string dir = test::temp_dir("demo-video");
  std::string out;
  ASSERT_EQ(test::run_cli("demo -o " + dir + "/demo.mp4 --width 640 --height 360 --quiet", &out), 0) << out;
  const std::string mp4 = dir + "/demo.mp4";
  for (const char* f : {"demo.mp4", "demo.bvh", "demo.glb", "demo.json", "demo.png", "demo.wav"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  const std::string v = ffprobe(mp4, "stream=codec_name,width,height,pix_fmt,color_space,nb_frames,start_time,duration");
  EXPECT_NE(v.find("codec_name=h264"), std::string::npos) << v;
  EXPECT_NE(v.find("codec_name=aac"), std::string::npos) << v;
  EXPECT_NE(v.find("width=640"), std::string::npos) << v;
  EXPECT_NE(v.find("height=360"), std::string::npos) << v;
  EXPECT_NE(v.find("pix_fmt=yuv420p"), std::string::npos) << v;
  EXPECT_NE(v.find("color_space=bt709"), std::string::npos) << v;
  EXPECT_EQ(field(v, "start_time", 0), 0.0);
  EXPECT_EQ(field(v, "start_time", 1), 0.0);
  const double vdur = field(v, "duration", 0), adur = field(v, "duration", 1);
  EXPECT_NEAR(vdur, adur, 1.0 / 30 + 1e-3);
  EXPECT_EQ(field(v, "nb_frames", 0), std::round(adur * 30));
  // faststart: the moov atom comes before the media data.
  std::ifstream in(mp4, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), head.size());
  EXPECT_LT(head.find("moov"), head.find("mdat"));
  // A frame from the middle: not empty, and the dancer (the orange torso) lies inside it.
  ASSERT_EQ(std::system(("ffmpeg -loglevel error -y -ss " + std::to_string(vdur / 2) + " -i " + mp4 +
                         " -frames:v 1 " + dir + "/mid.png").c_str()),
            0);
  OIIO::ImageBuf img(dir + "/mid.png");
  ASSERT_TRUE(img.read());
  int orange = 0, x0 = 1 << 20, x1 = -1, y0 = 1 << 20, y1 = -1;
  for (int y = 0; y < 360; ++y)
    for (int x = 0; x < 640; ++x) {
      float p[3];
      img.getpixel(x, y, p, 3);
      if (p[0] > 0.75f && p[1] > 0.45f && p[1] < 0.85f && p[2] < 0.55f) {
        ++orange;
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
    }
  EXPECT_GT(orange, 300);
  EXPECT_GT(x0, 5);
  EXPECT_LT(x1, 635);
  EXPECT_GT(y0, 5);
  EXPECT_LT(y1, 355);
}

// The demo clips' poses, one after another.
std::vector<Pose> demo_poses() {
  std::vector<Pose> frames;
  for (auto& dc : assets::make_demo_motion_library()) {
    MotionClip c = make_motion_clip(dc.bvh, dc.name, 0, MotionParams{});
    frames.insert(frames.end(), c.poses.begin(), c.poses.end());
  }
  return frames;
}

// Planned a block at a time, each frame's camera is the one a plan of the whole dance gives it, bit
// for bit, with any block size (one frame, blocks shorter and longer than the smoothings' reach),
// for a smoothing that reaches past both ends and for none at all.
TEST(Render, TheCameraPlannedInBlocksIsTheWholeDancesPlan) {
  const std::vector<Pose> frames = demo_poses();
  ASSERT_GT(frames.size(), 600u);
  for (double smooth : {0.6, 0.0, 30.0}) {
    RenderOptions ro;
    ro.camera_smooth = smooth;
    CameraPlan whole(frames, ro, frames.size());
    // (A block of one frame plans its whole reach for each frame: 30 s of smoothing reaches 8,000
    // frames, too slow for a test, and no different from a block of 7.)
    for (size_t block : {size_t(1), size_t(7), size_t(100), size_t(256)}) {
      if (block == 1 && smooth > 1) continue;
      CameraPlan plan(frames, ro, block);
      for (size_t i = 0; i < frames.size(); ++i) {
        ASSERT_EQ(plan(i).eye, whole(i).eye) << "smoothing " << smooth << " s, block " << block << ", frame " << i;
        ASSERT_EQ(plan(i).target, whole(i).target) << "smoothing " << smooth << " s, block " << block << ", frame " << i;
      }
      // Asked out of order, a block is planned again: the same views.
      for (size_t i : {frames.size() - 1, size_t(0), frames.size() / 2, size_t(1)}) ASSERT_EQ(plan(i).eye, whole(i).eye) << i;
    }
  }
}

TEST(Render, CameraKeepsEveryJointInFrame) {
  const std::vector<Pose> frames = demo_poses();
  RenderOptions ro;
  CameraPath cam = plan_camera(frames, ro);
  const double tv = std::tan(cam.vertical_fov / 2), th = tv * 16.0 / 9.0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const glm::dvec3 f = glm::normalize(cam.target[i] - cam.eye[i]);
    const glm::dvec3 r = glm::normalize(glm::cross(f, glm::dvec3(0, 1, 0))), u = glm::cross(r, f);
    for (auto& p : frames[i]) {
      const glm::dvec3 d = p - cam.eye[i];
      const double z = glm::dot(d, f);
      ASSERT_GT(z, 0);
      EXPECT_LT(std::abs(glm::dot(d, r) / z), th * 0.95) << i;
      EXPECT_LT(std::abs(glm::dot(d, u) / z), tv * 0.95) << i;
    }
    // Smooth: the camera moves less than 10 cm per frame.
    if (i) {
      EXPECT_LT(glm::length(cam.eye[i] - cam.eye[i - 1]), 0.1) << i;
    }
  }
}

}  // namespace
}  // namespace dg
