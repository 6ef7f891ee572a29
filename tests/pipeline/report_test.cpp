// The dance report's file: streamed out, the same text as dump(1) and a newline, its per-frame
// arrays made from their curves as they are written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "assets/demo_motion.h"
#include "compute/backend.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/pipeline/dance_pipeline.h"
#include "host/pipeline/report.h"
#include "tests/support/test_signals.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// Nested objects and arrays, floats that need all 17 digits, integers, strings with quotes,
// control and non-ASCII characters, empty containers, null and booleans, and a per-frame array
// longer than the stream's 64 kB buffer: byte for byte what dump(1) gives.
TEST(Report, TheStreamedFileIsTheDumpsText) {
  nlohmann::json j;
  j["song"] = "a \"quoted\"\ttab and caf\xc3\xa9";
  j["tempo_bpm"] = 117.19999999999999;
  j["beats"] = 31;
  j["silent"] = false;
  j["none"] = nullptr;
  j["empty_object"] = nlohmann::json::object();
  j["empty_array"] = nlohmann::json::array();
  j["segments"] = {{{"clip", "dance_1"}, {"from", 0}, {"to", 12}}, {{"transition", 3}, {"frames", 7}}};
  std::vector<double> frames;
  for (int i = 0; i < 30000; ++i) frames.push_back(std::sin(i * 0.001) / 3);
  j["features"]["mc_stop"] = frames;
  const std::string path = test::temp_dir("report") + "/r.json";
  write_report(path, j);
  EXPECT_EQ(read_all(path), j.dump(1) + "\n");
  for (auto& e : std::filesystem::directory_iterator(std::filesystem::path(path).parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
  // The per-frame array made as the writer reaches it (null in the document): the same file.
  nlohmann::json deferred_doc = j;
  deferred_doc["features"]["mc_stop"] = nullptr;
  write_report(path, deferred_doc, {{"/features/mc_stop", numbers_of(frames)}});
  EXPECT_EQ(read_all(path), j.dump(1) + "\n");
}

// A dance's report with its per-frame arrays made from their curves as they are written is the
// report built with them, byte for byte, and they are null in the document the dance keeps.
TEST(Report, TheDancesPerFrameArraysWrittenFromTheirCurvesAreTheBuiltOnes) {
  auto cpu = compute::make_cpu_backend();
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  DanceRequest req;
  req.graph = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  const std::string dir = test::temp_dir("report-arrays");
  write_wav(dir + "/song.wav", test::chord_song(120, 4, 6, 22050, nullptr, nullptr), 22050, 1);
  req.song_path = req.audio_track_path = dir + "/song.wav";
  req.quiet = true;
  req.report_timing = false;
  req.out.report = dir + "/dance.json";
  const DanceResult res = run_dance(req, *cpu);
  const nlohmann::json built = dance_report(req, res, res.quality, *cpu);
  EXPECT_EQ(read_all(req.out.report), built.dump(1) + "\n");
  for (const char* p : {"/features/mc_stop", "/features/energy_h_per_s", "/music/asc_beat", "/music/loudness/momentary_lufs"}) {
    const nlohmann::json::json_pointer at(p);
    EXPECT_TRUE(res.report.at(at).is_null()) << p;
    EXPECT_EQ(built.at(at).size(), res.frames.size()) << p;
  }
}

}  // namespace
}  // namespace dg
