// The parameter tables: defaults come from a default-constructed struct whatever the bound
// object holds, values are range-checked, rules between parameters hold, and help and the
// report say what they should. Also the small util pieces: Location, temporary paths, Stopwatch.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <thread>

#include "host/music/analysis.h"
#include "host/synth/synthesis.h"
#include "host/util/atomic_file.h"
#include "host/util/error.h"
#include "host/util/params.h"
#include "host/util/stopwatch.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

struct Toy {
  double rate = 2.5;
  int count = 3;
  bool loud = false;
  std::string mode = "a";
  int side = 0;
  static const std::vector<ParamDecl<Toy>>& params();
  static const std::vector<ParamRule>& param_rules();
};
const std::vector<ParamDecl<Toy>>& Toy::params() {
  static const std::vector<ParamDecl<Toy>> t = {
      {"rate", "Hz", 1.0, 10.0, &Toy::rate, "a rate"},
      {"count", "", 1, 2147483647, &Toy::count, "a count"},
      {"loud", "", 0, 0, &Toy::loud, "a switch"},
      {"mode", "", 0, 0, &Toy::mode, "a mode", {"a", "b"}},
      {"side", "px", 64, 4096, &Toy::side, "a side", {}, kZeroAllowed | kEven},
  };
  return t;
}
const std::vector<ParamRule>& Toy::param_rules() {
  static const std::vector<ParamRule> r = {{"rate", "count"}};
  return r;
}

TEST(Params, DefaultsComeFromTheStructNotFromTheBoundObject) {
  Toy t;
  t.rate = 7;  // the user's value
  t.count = 9;
  ParamTable table = bind_params("toy", t);
  const auto j = table.to_json();
  EXPECT_EQ(j["rate"]["value"], 7.0);
  EXPECT_EQ(j["rate"]["default"], 2.5);
  EXPECT_EQ(j["count"]["default"], 3.0);
  // The bug this fixes: dance --window 5 --report r.json wrote "window": {"default": 5}.
  SynthParams sp;
  sp.window = 5;
  const auto sj = bind_params("synthesis", sp).to_json();
  EXPECT_EQ(sj["window"]["value"], 5.0);
  EXPECT_EQ(sj["window"]["default"], 3.0);
  EXPECT_EQ(sj["rhythm-only"]["default"], false);
}

TEST(Params, SetChecksTypesRangesChoicesAndChecks) {
  Toy t;
  ParamTable table = bind_params("toy", t);
  table.set("rate", "4.5");
  EXPECT_EQ(t.rate, 4.5);
  table.set("loud", "1");
  EXPECT_TRUE(t.loud);
  table.set("mode", "b");
  EXPECT_EQ(t.mode, "b");
  table.set("side", "0");  // 0 is allowed besides the range
  EXPECT_EQ(t.side, 0);
  EXPECT_NE(test::usage_message([&] { table.set("rate", "11"); }).find("rate: 11 is out of range [1, 10] Hz"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("rate", "fast"); }).find("is not a number"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("count", "2.5"); }).find("must be an integer"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("mode", "c"); }).find("'c' is not one of a, b"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("side", "32"); }).find("out of range 0 or [64, 4096]"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("side", "101"); }).find("must be even"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("loud", "maybe"); }).find("not on or off"), std::string::npos);
  EXPECT_NE(test::usage_message([&] { table.set("nothing", "1"); }).find("unknown parameter"), std::string::npos);
  EXPECT_EQ(t.rate, 4.5);  // a refused value leaves the field as it was
}

TEST(Params, RulesNameBothParameters) {
  Toy t;
  t.rate = 5;
  t.count = 4;
  EXPECT_NE(test::usage_message([&] { validate_params("toy", t); }).find("toy parameter rate (5) must be below count (4)"),
            std::string::npos);
  t.count = 6;
  EXPECT_NO_THROW(validate_params("toy", t));
  // The real tables' rules: the domain code refuses, naming parameters rather than flags.
  MusicParams mp;
  mp.tempo_min = 250;
  EXPECT_NE(test::usage_message([&] { validate_params("music analysis", mp); }).find("tempo-min (250) must be below tempo-max"),
            std::string::npos);
  mp = MusicParams{};
  mp.nfft = 1000;
  EXPECT_NE(test::usage_message([&] { validate_params("music analysis", mp); }).find("nfft: 1000 must be a power of two"),
            std::string::npos);
  SynthParams sp;
  sp.rhythm_only = sp.random_walk = true;
  EXPECT_NE(test::usage_message([&] { validate_params("synthesis", sp); }).find("exclude each other"), std::string::npos);
}

TEST(Params, HelpPrintsIntegersAsIntegersAndEveryKind) {
  Toy t;
  const std::string h = bind_params("toy", t).help();
  EXPECT_NE(h.find("(default 3; [1, 2147483647])"), std::string::npos) << h;
  EXPECT_EQ(h.find("e+09"), std::string::npos) << h;
  EXPECT_NE(h.find("--loud "), std::string::npos) << h;  // a switch takes no value
  EXPECT_EQ(h.find("--loud X"), std::string::npos) << h;
  EXPECT_NE(h.find("one of a, b"), std::string::npos) << h;
  EXPECT_NE(h.find("(default 2.5 Hz; [1, 10] Hz)"), std::string::npos) << h;
}

TEST(Util, LocationSaysFileAndLineOrTime) {
  EXPECT_EQ((Location{"a.bvh", 12}.str()), "a.bvh:12");
  EXPECT_EQ((Location{"song.mp3", 0, 61.5}.str()), "song.mp3 at 61.500 s");
  EXPECT_EQ((Location{"x.json"}.str()), "x.json");
  EXPECT_EQ(std::string(input_error(Location{"a.bvh", 3}, "bad").what()), "a.bvh:3: bad");
}

TEST(Util, TemporaryPathIsHiddenBesideTheTargetWithPidAndName) {
  const std::string pid = std::to_string(::getpid());
  EXPECT_EQ(temporary_path("out/dance.mp4"), "out/.partial-" + pid + "-dance.mp4");
  EXPECT_EQ(temporary_path("plot.png"), ".partial-" + pid + "-plot.png");
}

TEST(Util, StopwatchLapRestartsTheCount) {
  Stopwatch w;
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  const double first = w.lap();
  const double after = w.seconds();
  EXPECT_GE(first, 0.03);
  EXPECT_LT(after, first);  // the lap started the count again
}

}  // namespace
}  // namespace dg
