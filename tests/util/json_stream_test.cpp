// write_json: the same bytes as nlohmann's dump(indent), its deferred arrays made at their places.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "host/util/json_stream.h"

namespace dg {
namespace {

// A document with every kind of value: nested objects and arrays, empty ones, escaped and
// non-ASCII strings, keys that a JSON pointer must escape, integers, floats, NaN (null in JSON),
// and placeholders (null) where the deferred arrays go.
nlohmann::json sample_document(std::mt19937& rng, DeferredArrays& deferred, nlohmann::json& whole) {
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  auto numbers = [&](size_t n) {
    std::vector<double> v(n);
    for (double& x : v) x = u(rng) / (1 + (rng() % 7));
    if (n > 3) v[1] = std::numeric_limits<double>::quiet_NaN(), v[2] = 1e-300, v[3] = static_cast<float>(v[3]);
    return v;
  };
  nlohmann::json doc = {{"name", "a \"quoted\" line\nwith \\ and caf\u00e9"},
                        {"count", 42},
                        {"negative", -7},
                        {"ratio", 0.1},
                        {"empty_object", nlohmann::json::object()},
                        {"empty_array", nlohmann::json::array()},
                        {"flags", {true, false, nullptr}},
                        {"a/b~c", {{"inner", 1}}},
                        {"list", {{{"x", 1}}, {{"x", 2}}, {{"x", nullptr}, {"y", "z"}}}},
                        {"music", {{"grid", {{"fps", 30}}}, {"loudness", {{"integrated", -14.2}}}}}};
  whole = doc;
  auto defer = [&](const std::string& pointer, std::vector<double> values) {
    doc[nlohmann::json::json_pointer(pointer)] = nullptr;
    whole[nlohmann::json::json_pointer(pointer)] = values;
    deferred[pointer] = [values](const std::function<void(double)>& emit) {
      for (double x : values) emit(x);
    };
  };
  defer("/features", numbers(1 + rng() % 50));          // at the top
  defer("/music/asc_beat", numbers(200));                // one level down
  defer("/music/loudness/momentary_lufs", numbers(37));  // two levels down
  defer("/list/2/x", numbers(5));                        // inside an array's object
  defer("/a~1b~0c/inner", numbers(3));                   // under a key with / and ~
  defer("/music/empty", {});                             // an empty one: []
  return doc;
}

TEST(JsonStream, WritesWhatDumpWritesWithTheDeferredArraysInPlace) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    DeferredArrays deferred;
    nlohmann::json whole;
    const nlohmann::json doc = sample_document(rng, deferred, whole);
    for (int indent : {0, 1, 4}) {
      std::ostringstream out;
      write_json(out, doc, indent, deferred);
      ASSERT_EQ(out.str(), whole.dump(indent)) << "trial " << trial << ", indent " << indent;
      std::ostringstream plain;  // with nothing deferred, the document itself
      write_json(plain, whole, indent);
      ASSERT_EQ(plain.str(), whole.dump(indent));
    }
  }
}

TEST(JsonStream, AnArrayIsMadeOnlyWhenItsPlaceIsWritten) {
  int made = 0;
  DeferredArrays deferred;
  deferred["/here"] = [&](const std::function<void(double)>& emit) { ++made, emit(1), emit(2); };
  deferred["/nowhere/deep"] = [&](const std::function<void(double)>& emit) { ++made, emit(3); };  // no such place
  std::ostringstream out;
  write_json(out, {{"here", nullptr}, {"other", 1}}, 1, deferred);
  EXPECT_EQ(made, 1);
  EXPECT_EQ(out.str(), nlohmann::json({{"here", {1.0, 2.0}}, {"other", 1}}).dump(1));
}

}  // namespace
}  // namespace dg
