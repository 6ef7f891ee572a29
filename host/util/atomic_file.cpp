#include "host/util/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "host/util/error.h"

namespace dg {

std::string temporary_path(const std::string& target) {
  const std::filesystem::path p(target);
  return (p.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-" + p.filename().string())).string();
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
  temp_ = temporary_path(target_);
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
