#include "host/util/atomic_file.h"

#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "host/util/error.h"

namespace dg {

namespace {
constexpr const char* kPartialPrefix = ".partial-";
}  // namespace

std::string temporary_path(const std::string& target) {
  const std::filesystem::path p(target);
  return (p.parent_path() / (kPartialPrefix + std::to_string(::getpid()) + "-" + p.filename().string())).string();
}

int remove_stale_partials(const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  int removed = 0;
  const std::string prefix = kPartialPrefix;
  for (fs::directory_iterator it(folder.empty() ? "." : folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const size_t dash = name.find('-', prefix.size());
    if (dash == std::string::npos || dash == prefix.size()) continue;
    const std::string digits = name.substr(prefix.size(), dash - prefix.size());
    if (digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid <= 0 || pid == ::getpid()) continue;
    // Gone: kill(pid, 0) fails with ESRCH (EPERM means it runs under another user).
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    if (it->is_regular_file(rm) && fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

std::string begin_partial(const std::string& target) {
  remove_stale_partials(std::filesystem::path(target).parent_path().string());
  return temporary_path(target);
}

AtomicFile::AtomicFile(std::string target) : target_(std::move(target)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (target_.empty()) throw output_error("empty output path");
  if (fs::is_directory(target_, ec)) throw output_error(target_ + ": is a directory");
  // Never rename over a device, pipe or socket.
  if (fs::exists(target_, ec) && !fs::is_regular_file(target_, ec)) throw output_error(target_ + ": exists and is not a regular file");
  fs::path parent = fs::path(target_).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec)) throw output_error(target_ + ": folder " + parent.string() + " does not exist");
  temp_ = begin_partial(target_);
  file_ = std::fopen(temp_.c_str(), "wb");
  if (!file_) throw output_error(target_ + ": cannot write (" + std::strerror(errno) + ")");
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicFile::commit() {
  if (file_) {
    const bool ok = std::fflush(file_) == 0 && !std::ferror(file_) && ::fsync(::fileno(file_)) == 0;
    const int err = errno;
    std::fclose(file_);
    file_ = nullptr;
    if (!ok) throw output_error(target_ + ": write failed (" + std::strerror(err) + ")");
  }
  if (std::rename(temp_.c_str(), target_.c_str()) != 0)
    throw output_error(target_ + ": cannot rename the finished file into place (" + std::strerror(errno) + ")");
  committed_ = true;
}

void write_file_atomic(const std::string& path, const std::string& contents) {
  AtomicFile f(path);
  if (std::fwrite(contents.data(), 1, contents.size(), f.stream()) != contents.size())
    throw output_error(path + ": write failed (disk full?)");
  f.commit();
}

}  // namespace dg
