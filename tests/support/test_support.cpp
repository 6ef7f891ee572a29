#include "tests/support/test_support.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <unistd.h>
#include <vector>
#include <sys/wait.h>

#include "host/util/error.h"

namespace dg::test {

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

std::string data_dir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("DANCEGRAPH_DATA")) return fs::exists(env) ? env : "";
  const fs::path candidates[] = {fs::path(DG_SOURCE_DIR) / "../shared/data", fs::path(DG_SOURCE_DIR) / "../../shared/data"};
  for (auto& c : candidates)
    if (fs::exists(c / "README.md")) return fs::canonical(c).string();
  return "";
}

std::unique_ptr<compute::Backend> vulkan_backend_or_skip(uint64_t max_buffer_bytes) {
  compute::BackendOptions o;
  o.choice = compute::BackendChoice::Vulkan;
  o.validation = std::getenv("DANCEGRAPH_VALIDATION") != nullptr;
  o.max_buffer_bytes = max_buffer_bytes;
  try {
    return compute::make_vulkan_backend(o);
  } catch (const Error& e) {
    if (in_ci()) ADD_FAILURE() << "CI=true but no Vulkan device: " << e.what();
    return nullptr;
  }
}

namespace {

// The folders this process made, removed when it exits: every run of the tests left them behind
// (the MIDI renders alone are 180 MB a run). A forked child's exit leaves its parent's alone.
struct TempDirs {
  std::mutex mu;
  std::vector<std::string> paths;
  const pid_t owner = ::getpid();
  ~TempDirs() {
    if (::getpid() != owner || std::getenv("DANCEGRAPH_KEEP_TEST_FILES")) return;
    for (const auto& p : paths) {
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
    }
  }
};
TempDirs& temp_dirs() {
  static TempDirs dirs;
  return dirs;
}

}  // namespace

std::string temp_dir(const std::string& name) {
  namespace fs = std::filesystem;
  fs::path p = fs::temp_directory_path() / ("dancegraph-test-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  TempDirs& dirs = temp_dirs();
  std::lock_guard<std::mutex> lock(dirs.mu);
  dirs.paths.push_back(p.string());
  return p.string();
}

std::vector<std::string> decoded_frame_hashes(const std::string& mp4) {
  std::vector<std::string> out;
  FILE* f = popen(("ffmpeg -loglevel error -i " + mp4 + " -map 0:v -f framemd5 - 2>&1").c_str(), "r");
  if (!f) return out;
  char line[512];
  while (std::fgets(line, sizeof line, f))
    if (line[0] != '#') {
      const std::string s = line;
      out.push_back(s.substr(s.rfind(',') + 1));
    }
  pclose(f);
  return out;
}

int run_cli(const std::string& args, std::string* output) {
  std::string cmd = std::string(DG_BINARY) + " " + args + " 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  if (!f) return -1;
  std::array<char, 4096> buf;
  std::string out;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) out.append(buf.data(), n);
  int status = ::pclose(f);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const char* const kTinyBvh =
    "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Chest\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
    "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: .0333333\n"
    "1 2 3 0 0 0 0 0 0\r\n1 2 3 90 0 0 0 0 0\n";

std::string usage_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Usage) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return {};
}

std::string web_dir() { return DG_WEB_DIR; }
bool web_clients_ready() {
  return std::filesystem::exists(web_dir() + "/node_modules/.dancegraph-installed") &&
         std::system("command -v node > /dev/null") == 0;
}
nlohmann::json run_node(const std::string& script_and_args) {
  const std::string cmd = "node " + web_dir() + "/" + script_and_args + " 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  const int status = ::pclose(f);
  EXPECT_EQ(status, 0) << cmd << "\n" << out;
  const size_t brace = out.rfind("\n{") == std::string::npos ? out.find('{') : out.rfind("\n{") + 1;
  try {
    return nlohmann::json::parse(out.substr(brace == std::string::npos ? 0 : brace));
  } catch (const std::exception&) {
    ADD_FAILURE() << cmd << " printed no JSON:\n" << out;
    return {};
  }
}

}  // namespace dg::test
