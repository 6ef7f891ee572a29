#include "host/util/block_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "host/util/error.h"

namespace dg {

BlockFile& BlockFile::operator=(BlockFile&& o) noexcept {
  if (this == &o) return *this;
  if (fd_ >= 0) ::close(fd_);
  what_ = std::move(o.what_);
  dir_ = std::move(o.dir_);
  fd_ = std::exchange(o.fd_, -1);
  return *this;
}

BlockFile::~BlockFile() {
  if (fd_ >= 0) ::close(fd_);
}

void BlockFile::open() {
  std::error_code ec;
  dir_ = std::filesystem::temp_directory_path(ec).string();
  if (ec) {  // TMPDIR names no folder
    const char* env = std::getenv("TMPDIR");
    throw output_error(std::string(env ? env : "TMPDIR") + ": cannot make a temporary file for " + what_ +
                       " (not a folder); set TMPDIR to a writable folder");
  }
#ifdef O_TMPFILE
  fd_ = ::open(dir_.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
#endif
  if (fd_ < 0) {
    // No O_TMPFILE on this file system: a named file, unlinked at once.
    std::string name = (std::filesystem::path(dir_) / "dancegraph-blocks-XXXXXX").string();
    fd_ = ::mkstemp(name.data());
    if (fd_ >= 0) ::unlink(name.c_str());
  }
  if (fd_ < 0)
    throw output_error(dir_ + ": cannot make a temporary file for " + what_ + " (" + std::strerror(errno) +
                       "); set TMPDIR to a writable folder");
}

void BlockFile::write(const void* data, size_t bytes, uint64_t offset) {
  if (fd_ < 0) open();
  const auto* p = static_cast<const char*>(data);
  for (size_t done = 0; done < bytes;) {
    const ssize_t w = ::pwrite(fd_, p + done, bytes - done, static_cast<off_t>(offset + done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      throw output_error(dir_ + ": writing " + what_ + " to a temporary file failed (" +
                         std::string(w < 0 ? std::strerror(errno) : "no space written") + "); set TMPDIR to a folder with room");
    done += static_cast<size_t>(w);
  }
}

void BlockFile::read(void* data, size_t bytes, uint64_t offset) const {
  auto* p = static_cast<char*>(data);
  for (size_t done = 0; done < bytes;) {
    const ssize_t r = ::pread(fd_, p + done, bytes - done, static_cast<off_t>(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0)
      throw internal_error(dir_ + ": reading " + what_ + " back from their temporary file failed (" +
                           std::string(r < 0 ? std::strerror(errno) : "short file") + ")");
    done += static_cast<size_t>(r);
  }
}

}  // namespace dg
