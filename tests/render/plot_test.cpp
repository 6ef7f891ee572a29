// The feature plot: a PNG of the stated size with a red bar at each beat in the top panel and
// the blue motion curve; an unwritable path is an output error that leaves nothing behind.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>

#include <filesystem>

#include "host/util/error.h"
#include "render/plot.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

TEST(Plot, BeatsAreRedBarsAndTheMotionIsABlueCurve) {
  const std::string dir = test::temp_dir("plot");
  const size_t n = 301;  // 10 s at 30 fps
  std::vector<float> beat(n, 0.0f), stop(n, 0.0f), ai(n), mi(n);
  for (size_t i = 0; i < n; i += 15) beat[i] = 1.0f;
  for (size_t i = 0; i < n; ++i) stop[i] = 0.5f, ai[i] = std::sin(i * 0.1f), mi[i] = std::cos(i * 0.1f);
  write_feature_plot(dir + "/p.png", 30, beat, stop, ai, mi);
  OIIO::ImageBuf img(dir + "/p.png");
  ASSERT_TRUE(img.read()) << img.geterror();
  EXPECT_EQ(img.spec().width, 1600);
  EXPECT_EQ(img.spec().height, 700);
  auto is = [&](int x, int y, float r, float g, float b) {
    float px[3];
    img.getpixel(x, y, px, 3);
    return std::abs(px[0] - r) < 0.02f && std::abs(px[1] - g) < 0.02f && std::abs(px[2] - b) < 0.02f;
  };
  // Frame 15 (a beat) sits at x = 40 + 15/300 * 1520 = 116: red above the top panel's axis.
  int red_at_beat = 0, red_between = 0;
  for (int y = 45; y < 330; ++y) red_at_beat += is(116, y, 210 / 255.f, 40 / 255.f, 40 / 255.f);
  for (int y = 45; y < 330; ++y) red_between += is(135, y, 210 / 255.f, 40 / 255.f, 40 / 255.f);
  EXPECT_GT(red_at_beat, 50);
  EXPECT_EQ(red_between, 0);
  int blue = 0;
  for (int y = 360; y < 660; ++y) blue += is(800, y, 40 / 255.f, 80 / 255.f, 210 / 255.f);
  EXPECT_GT(blue, 0);
}

TEST(Plot, UnwritablePathIsAnOutputErrorAndLeavesNothing) {
  const std::string dir = test::temp_dir("plot_bad");
  std::vector<float> v(10, 1.0f);
  try {
    write_feature_plot(dir + "/missing/p.png", 30, v, v, v, v);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Output);
    EXPECT_NE(std::string(e.what()).find("p.png"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
}  // namespace dg
