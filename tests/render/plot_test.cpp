// The feature plot: readable alone (title, axes, legend, downbeats, figures, in a real font),
// checked against a golden image; its beats and curves where the data put them; the SVG variant
// carries the same text; an unwritable path is an output error that leaves nothing behind.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "host/util/error.h"
#include "render/plot.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

// 10 s at 30 fps: a beat every 0.5 s (every fourth a chord change), a downbeat every 2 s.
FeaturePlot fixed_plot() {
  FeaturePlot f;
  f.title = "song.wav danced with clips (15 clips)";
  f.fps = 30;
  const size_t n = 301;
  f.asc_beat.assign(n, 0.0f);
  f.mc_stop.assign(n, 0.0f);
  for (size_t i = 0; i < n; i += 15) f.asc_beat[i] = (i % 60 == 0) ? 1.0f : 0.5f;
  for (size_t i = 0; i < n; ++i) {
    f.mc_stop[i] = 0.4f * std::exp(-0.5f * std::pow((float(i % 15) - 1.0f) / 2.0f, 2.0f));
    f.asc_intensity.push_back(0.6f * std::sin(float(i) * 0.05f));
    f.mc_intensity.push_back(0.5f * std::sin(float(i) * 0.05f - 0.3f));
  }
  for (double t = 0; t < 10; t += 2) f.downbeats_s.push_back(t);
  f.figures = {"120.0 BPM, metre 4, 20 beats", "beat alignment 0.31 (shifted beats 0.18)", "energy 0.90 h/s (library 0.59)"};
  return f;
}

// Regenerate with DANCEGRAPH_UPDATE_GOLDEN=1 after an intended change of the plot, and look at it.
TEST(Plot, GoldenImageWithTitleAxesLegendAndFigures) {
  const std::string dir = test::temp_dir("plot");
  const std::string golden = std::string(DG_SOURCE_DIR) + "/tests/golden/plot.png";
  if (std::getenv("DANCEGRAPH_UPDATE_GOLDEN")) write_feature_plot(golden, fixed_plot());
  write_feature_plot(dir + "/p.png", fixed_plot());
  OIIO::ImageBuf got(dir + "/p.png"), want(golden);
  ASSERT_TRUE(got.read()) << got.geterror();
  ASSERT_TRUE(want.read()) << "missing golden image " << golden;
  EXPECT_EQ(got.spec().width, 1600);
  EXPECT_EQ(got.spec().height, 800);
  // The same FreeType and font give the same pixels; the tolerance allows a level of antialiasing.
  auto cmp = OIIO::ImageBufAlgo::compare(got, want, 0.02f, 0.02f);
  EXPECT_LE(cmp.nfail, 20u) << cmp.nfail << " pixels differ by more than 0.02 (max " << cmp.maxerror << ")";

  // Without its text, the same plot loses thousands of dark pixels: the text is really drawn.
  auto dark = [](const OIIO::ImageBuf& img, int x0, int y0, int x1, int y1) {
    int n = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        float p[3];
        img.getpixel(x, y, p, 3);
        n += p[0] < 0.3f && p[1] < 0.3f && p[2] < 0.3f;
      }
    return n;
  };
  EXPECT_GT(dark(got, 60, 5, 900, 45), 300) << "no title";
  EXPECT_GT(dark(got, 1255, 80, 1600, 160), 200) << "no legend";
  EXPECT_GT(dark(got, 40, 725, 1240, 745), 40) << "no time labels";
}

TEST(Plot, BeatsAreRedBarsWhereTheBeatsAreAndTheMotionIsABlueCurve) {
  const std::string dir = test::temp_dir("plot-bars");
  write_feature_plot(dir + "/p.png", fixed_plot());
  OIIO::ImageBuf img(dir + "/p.png");
  ASSERT_TRUE(img.read()) << img.geterror();
  auto is = [&](int x, int y, int r, int g, int b) {
    float px[3];
    img.getpixel(x, y, px, 3);
    return std::abs(px[0] - r / 255.f) < 0.02f && std::abs(px[1] - g / 255.f) < 0.02f && std::abs(px[2] - b / 255.f) < 0.02f;
  };
  // The plotting area runs from x = 70 to 1230 over frames 0..300: frame 15 (a beat) is at
  // x = 128, and x = 148 lies between beats.
  int red_at_beat = 0, red_between = 0, blue = 0;
  for (int y = 100; y < 360; ++y) red_at_beat += is(128, y, 210, 40, 40), red_between += is(148, y, 210, 40, 40);
  for (int y = 440; y < 720; ++y) blue += is(650, y, 40, 80, 210);
  EXPECT_GT(red_at_beat, 50);
  EXPECT_EQ(red_between, 0);
  EXPECT_GT(blue, 0);
  // Downbeats: dark marks at the top of the beat panel, at 0, 2, 4 s (x = 70, 302, 534), not at
  // the beat between (2.5 s, x = 418).
  for (int x : {302, 534}) EXPECT_TRUE(is(x, 85, 60, 60, 60)) << x;
  EXPECT_FALSE(is(418, 85, 60, 60, 60));
}

TEST(Plot, SvgVariantCarriesTheSameTextAndCurves) {
  const std::string dir = test::temp_dir("plot-svg");
  FeaturePlot f = fixed_plot();
  f.title = "a <b> & \"c\"";
  write_feature_plot(dir + "/p.svg", f);
  std::ifstream in(dir + "/p.svg");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string svg = ss.str();
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find("a &lt;b&gt; &amp; &quot;c&quot;"), std::string::npos);
  for (const char* s : {"ASC_beat", "MC_stop", "ASC_intensity", "MC_intensity", "downbeat", "time (s)",
                        "beat alignment 0.31", ">10</text>"})
    EXPECT_NE(svg.find(s), std::string::npos) << s;
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_EQ(svg.substr(svg.size() - 7), "</svg>\n");
}

// A three-hour dance's curves are drawn per pixel column (each column's extremes), so the plot
// stays small and the curve still covers its full range.
TEST(Plot, LongSongsAreDrawnPerColumn) {
  const std::string dir = test::temp_dir("plot-long");
  FeaturePlot f;
  f.title = "long";
  const size_t n = 3 * 3600 * 30;
  f.asc_beat.assign(n, 0.0f);
  f.mc_stop.assign(n, 0.1f);
  f.asc_intensity.assign(n, 0.0f);
  f.mc_intensity.assign(n, 0.0f);
  for (size_t i = 0; i < n; i += 15) f.asc_beat[i] = 1.0f;
  f.mc_intensity[n / 2] = 1.0f;  // one frame's spike must still show
  write_feature_plot(dir + "/p.svg", f);
  EXPECT_LT(std::filesystem::file_size(dir + "/p.svg"), 400000u);
  write_feature_plot(dir + "/p.png", f);
  OIIO::ImageBuf img(dir + "/p.png");
  ASSERT_TRUE(img.read());
  int blue_top = 0;
  for (int x = 640; x < 660; ++x)
    for (int y = 440; y < 470; ++y) {
      float p[3];
      img.getpixel(x, y, p, 3);
      blue_top += p[2] > 0.7f && p[0] < 0.3f;
    }
  EXPECT_GT(blue_top, 0) << "the one-frame spike is lost";
}

TEST(Plot, UnwritablePathIsAnOutputErrorAndLeavesNothing) {
  const std::string dir = test::temp_dir("plot_bad");
  for (const char* name : {"/missing/p.png", "/missing/p.svg"}) {
    try {
      write_feature_plot(dir + name, fixed_plot());
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Output);
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
}  // namespace dg
