// The argument parser: options and flags, one-letter options, values given with =, the
// parameter tables it owns, and its mistakes as usage errors that name the option.
#include <gtest/gtest.h>

#include "host/cli/args.h"
#include "host/synth/synthesis.h"
#include "host/util/error.h"
#include "tests/support/test_support.h"

namespace dg::cli {
namespace {

std::string usage_message(ArgParser& p, const std::vector<std::string>& args) {
  return test::usage_message([&] { p.parse(args); });
}

TEST(Args, OptionsFlagsPositionalsAndTables) {
  SynthParams sp;
  ArgParser p("dance", "dance [options]", "test");
  p.option("o", "OUT.mp4", "video");
  p.option("music", "SONG", "song");
  p.flag("quiet", "quiet");
  p.params(bind_params("synthesis", sp));
  p.parse({"-o", "x.mp4", "--music=a b.wav", "--quiet", "--window", "5", "--rhythm-only", "--start=-1", "rest"});
  EXPECT_EQ(p.get("o"), "x.mp4");
  EXPECT_EQ(p.get("music"), "a b.wav");
  EXPECT_TRUE(p.has("quiet"));
  EXPECT_FALSE(p.has("bvh"));
  EXPECT_EQ(p.get("bvh"), "");
  EXPECT_EQ(sp.window, 5.0);
  EXPECT_TRUE(sp.rhythm_only);
  EXPECT_EQ(sp.start, -1);
  EXPECT_TRUE(p.given("window"));
  EXPECT_FALSE(p.given("top-k"));
  EXPECT_EQ(p.positional(), std::vector<std::string>{"rest"});
  const std::string h = p.help();
  EXPECT_NE(h.find("  -o OUT.mp4"), std::string::npos) << h;
  EXPECT_EQ(h.find("--o "), std::string::npos) << h;
  EXPECT_NE(h.find("synthesis parameters:"), std::string::npos) << h;
}

TEST(Args, MistakesNameTheOption) {
  SynthParams sp;
  auto parser = [&] {
    ArgParser p("dance", "dance", "test");
    p.option("o", "OUT.mp4", "video");
    p.flag("quiet", "quiet");
    p.params(bind_params("synthesis", sp));
    return p;
  };
  {
    auto p = parser();
    EXPECT_NE(usage_message(p, {"--bogus"}).find("unknown option '--bogus'"), std::string::npos);
  }
  {
    auto p = parser();
    EXPECT_NE(usage_message(p, {"-o"}).find("-o needs a value (OUT.mp4)"), std::string::npos);
  }
  {
    auto p = parser();
    EXPECT_NE(usage_message(p, {"--quiet=1"}).find("--quiet takes no value"), std::string::npos);
  }
  {
    auto p = parser();
    EXPECT_NE(usage_message(p, {"--window", "0"}).find("--window: 0 is out of range [0.5, 20] s"), std::string::npos);
  }
  {
    auto p = parser();
    EXPECT_NE(usage_message(p, {"--top-k"}).find("--top-k needs a value"), std::string::npos);
  }
  {
    auto p = parser();  // rules between parameters are checked once everything is parsed
    EXPECT_NE(usage_message(p, {"--random-walk", "--rhythm-only"}).find("exclude each other"), std::string::npos);
  }
}

}  // namespace
}  // namespace dg::cli
