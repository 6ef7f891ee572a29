// The dance report's file: streamed out, the same text as dump(1) and a newline.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "host/pipeline/report.h"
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
}

}  // namespace
}  // namespace dg
