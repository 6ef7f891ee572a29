// The command line: a table of bad inputs for every command (message naming the input, the
// documented exit code, no output left behind), determinism end to end, and backend choice.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "assets/demo_motion.h"
#include "host/io/bvh.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

namespace fs = std::filesystem;

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::temp_dir("cli"));
    const std::string& d = *dir_;
    { std::ofstream(d + "/empty.bvh"); }
    { std::ofstream(d + "/garbage.bvh", std::ios::binary) << std::string("\x7f" "ELF\x01\x02\x00\x00garbage", 16); }
    { std::ofstream(d + "/text.wav") << "HIERARCHY\nROOT Hips\n"; }
    { std::ofstream(d + "/huge.bvh") << "HIERARCHY\nROOT Hips\n{\nOFFSET 1e308 1e308 1e999\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.03\n0 0 0\n"; }
    { std::ofstream(d + "/bad.dgraph") << "DGRAPH\r\nxxxx"; }
    fs::create_directories(d + "/nobvh");
    { std::ofstream(d + "/nobvh/readme.txt") << "no clips here"; }
    fs::create_directories(d + "/clips");
    for (auto& c : assets::make_demo_motion_library()) write_bvh(d + "/clips/" + c.name + ".bvh", c.bvh);
    // A short song: the demo's first 12 s.
    ASSERT_EQ(test::run_cli("demo -o " + d + "/song.mp4 --width 64 --height 64 --quiet"), 0);
    ASSERT_EQ(std::system(("ffmpeg -loglevel error -y -t 12 -i " + d + "/song.wav " + d + "/short.wav").c_str()), 0);
    // A file name that is not UTF-8.
    { std::ofstream(d + "/bad\xff\xfename.wav") << "x"; }
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string* dir_;
  const std::string& d() { return *dir_; }

  void expect(const std::string& args, int code, const std::string& needle, const std::string& must_not_exist = "") {
    std::string out;
    const int rc = test::run_cli(args, &out);
    EXPECT_EQ(rc, code) << "dancegraph " << args << "\n" << out;
    EXPECT_NE(out.find(needle), std::string::npos) << "dancegraph " << args << "\nmissing '" << needle << "' in:\n" << out;
    if (!must_not_exist.empty()) {
      EXPECT_FALSE(fs::exists(must_not_exist)) << must_not_exist << " was left behind";
    }
  }
};
std::string* Cli::dir_ = nullptr;

TEST_F(Cli, UsageErrorsExitTwo) {
  expect("frobnicate", 2, "unknown command 'frobnicate'");
  expect("beats --bogus x.wav", 2, "unknown option '--bogus'");
  expect("beats", 2, "expected one SONG");
  expect("beats " + d() + "/short.wav --format xml", 2, "--format: 'xml' is not one of txt, json");
  expect("beats " + d() + "/short.wav --hop 0", 2, "--hop: 0 is out of range");
  expect("beats " + d() + "/short.wav --tempo-min abc", 2, "is not a number");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --window 0 -o " + d() + "/o1.mp4", 2,
         "--window: 0 is out of range", d() + "/o1.mp4");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --width 100001", 2, "--width");
  expect("dance --music " + d() + "/short.wav", 2, "--motion");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --backend quantum", 2, "--backend: 'quantum'");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --preset warp", 2, "x264 preset");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --color-body pink", 2, "is not a colour");
  expect("graph " + d() + "/clips", 2, "-o LIB.dgraph is required");
  expect("graph " + d() + "/clips -o " + d() + "/t.dgraph --tile 10", 2, "--tile: 10 is out of range", d() + "/t.dgraph");
  expect("devices --help", 0, "usage: dancegraph devices");
  expect("--help", 0, "exit codes");
  // Cross-parameter rules name the parameters; they are checked before any work.
  expect("beats " + d() + "/short.wav --tempo-min 200 --tempo-max 100", 2, "tempo-min (200) must be below tempo-max (100)");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --rhythm-only --random-walk", 2,
         "rhythm-only and random-walk exclude each other");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --width 101", 2, "--width: 101 must be even");
  expect("beats " + d() + "/short.wav --nfft 1000", 2, "--nfft: 1000 must be a power of two");
  // An output named for another format than the one written.
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips -o " + d() + "/v.avi", 2,
         "v.avi: this output is written as .mp4", d() + "/v.avi");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --plot " + d() + "/p.jpg", 2,
         "p.jpg: this output is written as .png or .svg", d() + "/p.jpg");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --bvh " + d() + "/d.txt", 2, "as .bvh");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --gltf " + d() + "/d.fbx", 2, "as .glb or .gltf");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --report " + d() + "/r.txt", 2, "as .json");
  expect("dance --help", 0, "  -o OUT.mp4");
  expect("dance --help", 0, "(default 1; [0, 2147483647])");
}

TEST_F(Cli, BadInputFilesExitOneAndNameTheFile) {
  const std::string out = d() + "/out.mp4";
  expect("beats " + d() + "/missing.wav", 1, d() + "/missing.wav: no such file");
  expect("beats " + d(), 1, "is a directory");
  expect("beats " + d() + "/text.wav", 1, d() + "/text.wav: not a readable audio file");
  expect("beats " + d() + "/empty.bvh", 1, "empty.bvh");
  expect("beats \"" + d() + "/bad\xff\xfename.wav\"", 1, "not a readable audio file");
  expect("motion " + d() + "/empty.bvh", 1, "empty.bvh: empty file");
  expect("motion " + d() + "/garbage.bvh", 1, "garbage.bvh:1:");
  expect("motion " + d() + "/huge.bvh", 1, "huge.bvh:4: non-finite value");
  expect("motion " + d() + "/nobvh", 1, "holds no .bvh files");
  expect("motion " + d() + "/text.wav", 1, "text.wav:");
  expect("graph " + d() + "/nobvh -o " + d() + "/g.dgraph", 1, "holds no .bvh files", d() + "/g.dgraph");
  expect("dance --music " + d() + "/missing.wav --motion " + d() + "/clips -o " + out, 1, "no such file", out);
  expect("dance --music " + d() + "/text.wav --motion " + d() + "/clips -o " + out, 1, "not a readable audio file", out);
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/bad.dgraph -o " + out, 1, "bad.dgraph", out);
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/empty.bvh -o " + out, 1, "empty.bvh", out);
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --threshold 99 -o " + out, 1, "try --threshold", out);
}

TEST_F(Cli, UnwritableOutputsExitFourAndLeaveNothing) {
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips -o /nonexistent-dir/x.mp4", 4,
         "/nonexistent-dir/x.mp4: folder /nonexistent-dir does not exist");
  expect("dance --music " + d() + "/short.wav --motion " + d() + "/clips --bvh " + d(), 4, "is a directory");
  expect("beats " + d() + "/short.wav -o /nonexistent-dir/b.txt", 4, "does not exist");
  // A full disk, simulated by a file-size limit (writes fail with EFBIG): exit 4, nothing left.
  const std::string target = d() + "/full.json";
  const std::string cmd = "bash -c 'trap \"\" XFSZ; ulimit -f 1; " + std::string(DG_BINARY) + " beats " + d() +
                          "/short.wav --format json -o " + target + "' > " + d() + "/full.txt 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 4);
  std::ifstream in(d() + "/full.txt");
  std::string msg((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(msg.find("write failed"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(target));
  // The dance's report, streamed out, the same way.
  const std::string report = d() + "/full-report.json";
  const std::string dance = "bash -c 'trap \"\" XFSZ; ulimit -f 1; " + std::string(DG_BINARY) + " dance --music " + d() +
                            "/short.wav --motion " + d() + "/clips --quiet --report " + report + "' > " + d() + "/full.txt 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(dance.c_str())), 4);
  std::ifstream in2(d() + "/full.txt");
  msg.assign((std::istreambuf_iterator<char>(in2)), {});
  EXPECT_NE(msg.find("full-report.json: write failed"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(report));
  for (auto& e : fs::directory_iterator(d())) EXPECT_EQ(e.path().string().find(".partial-"), std::string::npos) << e.path();
}

TEST_F(Cli, SilenceIsAMessageAndExitZero) {
  std::vector<float> silence(44100 * 5, 0.0f);
  {
    // write a silent wav through ffmpeg's lavfi to avoid linking here
    ASSERT_EQ(std::system(("ffmpeg -loglevel error -y -f lavfi -i anullsrc=r=44100:cl=mono -t 5 " + d() + "/silence.wav").c_str()), 0);
  }
  std::string out;
  EXPECT_EQ(test::run_cli("beats " + d() + "/silence.wav", &out), 0);
  EXPECT_NE(out.find("silent"), std::string::npos) << out;
}

TEST_F(Cli, SameInputsAndSeedGiveIdenticalOutputs) {
  for (const char* backend : {"cpu", "vulkan"}) {
    std::string hashes[2];
    for (int run = 0; run < 2; ++run) {
      const std::string o = d() + "/det" + std::to_string(run);
      std::string out;
      ASSERT_EQ(test::run_cli("dance --music " + d() + "/short.wav --motion " + d() + "/clips --seed 3 --no-timing --backend " +
                                  backend + " --width 160 --height 90 --quiet -o " + o + ".mp4 --bvh " + o + ".bvh --report " + o + ".json",
                              &out),
                0)
          << out;
      // Decoded video frames, BVH and JSON.
      const std::string cmd = "ffmpeg -loglevel error -i " + o + ".mp4 -map 0:v -f framemd5 - | grep -v '^#' > " + o + ".md5";
      ASSERT_EQ(std::system(cmd.c_str()), 0);
    }
    for (const char* ext : {".bvh", ".json", ".md5"}) {
      std::ifstream a(d() + "/det0" + ext), b(d() + "/det1" + ext);
      std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
      EXPECT_FALSE(sa.empty()) << ext;
      EXPECT_EQ(sa, sb) << backend << ": " << ext << " differs between two runs";
    }
  }
}

// A long song's report without its per-frame arrays: the figures, segments and steps are those of
// the full report, the arrays are gone, and it is a fraction of the size.
TEST_F(Cli, NoReportFramesLeavesOutThePerFrameArraysAndKeepsTheRest) {
  const std::string base = "dance --music " + d() + "/short.wav --motion " + d() + "/clips --seed 3 --no-timing --quiet --report ";
  std::string out;
  ASSERT_EQ(test::run_cli(base + d() + "/full.json", &out), 0) << out;
  ASSERT_EQ(test::run_cli(base + d() + "/lean.json --no-report-frames", &out), 0) << out;
  const nlohmann::json full = nlohmann::json::parse(std::ifstream(d() + "/full.json"));
  const nlohmann::json lean = nlohmann::json::parse(std::ifstream(d() + "/lean.json"));
  EXPECT_TRUE(full["features"].contains("energy_h_per_s"));
  EXPECT_FALSE(lean["features"].contains("energy_h_per_s"));
  EXPECT_FALSE(lean["music"].contains("asc_intensity"));
  EXPECT_FALSE(lean["music"]["loudness"].contains("momentary_lufs"));
  EXPECT_EQ(lean["quality"], full["quality"]);
  EXPECT_EQ(lean["segments"], full["segments"]);
  EXPECT_EQ(lean["steps"], full["steps"]);
  EXPECT_EQ(lean["music"]["beats_s"], full["music"]["beats_s"]);
  EXPECT_LT(lean.dump().size(), full.dump().size() / 2);
}

TEST_F(Cli, DevicesListsLavapipeAndAutoPicksTheCpu) {
  std::string out;
  ASSERT_EQ(test::run_cli("devices", &out), 0);
  if (out.find("llvmpipe") == std::string::npos) GTEST_SKIP() << "no lavapipe here:\n" << out;
  EXPECT_NE(out.find("subgroup size"), std::string::npos);
  EXPECT_NE(out.find("maxStorageBufferRange"), std::string::npos);
  EXPECT_NE(out.find("--backend auto picks: cpu"), std::string::npos) << out;
}

TEST_F(Cli, MissingVulkanDriverFallsBackOrFailsClearly) {
  std::string out;
  // No ICD: auto falls back to the CPU with one line; vulkan is a device error (3).
  EXPECT_EQ(test::run_cli("beats " + d() + "/short.wav", &out), 0);
  const std::string env = "VK_ICD_FILENAMES=/nonexistent.json VK_DRIVER_FILES=/nonexistent.json ";
  const std::string cmd = env + DG_BINARY + " beats " + d() + "/short.wav --backend vulkan > " + d() + "/vk.txt 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 3);
  const std::string cmd2 = env + DG_BINARY + " beats " + d() + "/short.wav > /dev/null 2> " + d() + "/auto.txt";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd2.c_str())), 0);
  std::ifstream in(d() + "/auto.txt");
  std::string line, all;
  int lines = 0;
  while (std::getline(in, line)) all += line + "\n", ++lines;
  EXPECT_EQ(lines, 1) << all;
  EXPECT_NE(all.find("using the CPU"), std::string::npos) << all;
}

TEST_F(Cli, ConformanceCommandPassesOnThisDevice) {
  std::string out;
  const int rc = test::run_cli("conformance", &out);  // the full run, real inputs included
  if (out.find("Vulkan") != std::string::npos && rc == 3) GTEST_SKIP() << out;
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(" 0 failed"), std::string::npos) << out;
}

}  // namespace
}  // namespace dg
