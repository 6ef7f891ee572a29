// Shared helpers for the tests: the shared data folder and its skip rule (DEVELOPERS.md).
#pragma once
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "compute/backend.h"

namespace dg::test {

// ../shared/data, or "" when absent. Outside CI a data test skips with a message; under CI=true
// a missing folder fails the test.
std::string data_dir();
#define DG_REQUIRE_DATA(dir)                                                                       \
  std::string dir = ::dg::test::data_dir();                                                        \
  if (dir.empty()) {                                                                               \
    if (::dg::test::in_ci()) FAIL() << "CI=true but ../shared/data is missing";                    \
    GTEST_SKIP() << "../shared/data not found (set DANCEGRAPH_DATA); skipping a real-data test";   \
  }
bool in_ci();
std::unique_ptr<compute::Backend> vulkan_backend_or_skip(uint64_t max_buffer_bytes = 0);
// A fresh folder under the system's temporary folder, removed when this test process exits
// (DANCEGRAPH_KEEP_TEST_FILES=1 keeps it, to look at).
std::string temp_dir(const std::string& name);
int run_cli(const std::string& args, std::string* output = nullptr);  // runs the dancegraph binary
// A video's frames as ffmpeg decodes them: each frame's MD5 (framemd5), in order.
std::vector<std::string> decoded_frame_hashes(const std::string& mp4);

// The npm clients of tests/web (the Khronos glTF Validator, three.js in headless Chromium),
// installed in the build tree: whether they are, and one script's JSON answer (the last JSON
// object it prints; a test failure when it exits non-zero or prints none). Outside CI a test
// skips when they are absent; under CI=true it fails.
bool web_clients_ready();
std::string web_dir();
nlohmann::json run_node(const std::string& script_and_args);
#define REQUIRE_WEB_CLIENTS()                                                                             \
  do {                                                                                                    \
    if (!::dg::test::web_clients_ready()) {                                                               \
      if (::dg::test::in_ci()) FAIL() << "CI=true but the npm clients are not installed in " << ::dg::test::web_dir(); \
      GTEST_SKIP() << "node or the npm clients (" << ::dg::test::web_dir() << ") are not installed";      \
    }                                                                                                     \
  } while (0)

// A BVH of two joints (Hips, Chest) with CRLF and a leading-dot frame time: it parses, but it
// is no person.
extern const char* const kTinyBvh;
// The message of the dg::Error(Usage) that `f` throws; a test failure when it throws none or
// another kind.
std::string usage_message(const std::function<void()>& f);

}  // namespace dg::test
