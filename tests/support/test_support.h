// Shared helpers for the tests: the shared data folder and its skip rule (DEVELOPERS.md).
#pragma once
#include <gtest/gtest.h>

#include <functional>
#include <memory>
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
std::string temp_dir(const std::string& name);  // a fresh folder under the build tree
int run_cli(const std::string& args, std::string* output = nullptr);  // runs the dancegraph binary

// A BVH of two joints (Hips, Chest) with CRLF and a leading-dot frame time: it parses, but it
// is no person.
extern const char* const kTinyBvh;
// The message of the dg::Error(Usage) that `f` throws; a test failure when it throws none or
// another kind.
std::string usage_message(const std::function<void()>& f);

}  // namespace dg::test
