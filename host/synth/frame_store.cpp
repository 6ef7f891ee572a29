#include "host/synth/frame_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <type_traits>
#include <utility>

#include "host/util/error.h"

namespace dg {

static_assert(std::is_trivially_copyable_v<OutputFrame>, "frames go to the file as bytes");

FrameStore::Limits FrameStore::for_seconds(double hold_s, double fps) {
  Limits l;
  const double frames = std::ceil(std::max(0.0, hold_s) * std::max(1.0, fps));
  l.resident_blocks = std::max<size_t>(4, static_cast<size_t>(std::ceil(frames / double(l.block_frames))));
  return l;
}

FrameStore::FrameStore(Limits limits) : limits_(limits) {
  if (limits_.block_frames == 0) limits_.block_frames = 1;
  if (limits_.resident_blocks != 0 && limits_.resident_blocks < 3)
    throw internal_error("frame store: at least 3 blocks must stay in memory");
}

FrameStore::FrameStore(const std::vector<OutputFrame>& frames) : FrameStore(Limits{}) {
  for (const OutputFrame& f : frames) push_back(f);
}

FrameStore::FrameStore(const FrameStore& other) : FrameStore(other.limits_) {
  for (size_t i = 0; i < other.size(); ++i) push_back(other[i]);
}

FrameStore& FrameStore::operator=(const FrameStore& other) {
  if (this != &other) *this = FrameStore(other);
  return *this;
}

FrameStore::FrameStore(FrameStore&& o) noexcept
    : limits_(o.limits_),
      n_(std::exchange(o.n_, 0)),
      slots_(std::move(o.slots_)),
      slot_of_block_(std::move(o.slot_of_block_)),
      on_file_(std::move(o.on_file_)),
      tick_(o.tick_),
      last_block_(std::exchange(o.last_block_, -1)),
      last_frames_(std::exchange(o.last_frames_, nullptr)),
      last_dirty_(o.last_dirty_),
      fd_(std::exchange(o.fd_, -1)),
      dir_(std::move(o.dir_)) {}

FrameStore& FrameStore::operator=(FrameStore&& o) noexcept {
  if (this == &o) return *this;
  if (fd_ >= 0) ::close(fd_);
  limits_ = o.limits_;
  n_ = std::exchange(o.n_, 0);
  slots_ = std::move(o.slots_);
  slot_of_block_ = std::move(o.slot_of_block_);
  on_file_ = std::move(o.on_file_);
  tick_ = o.tick_;
  last_block_ = std::exchange(o.last_block_, -1);
  last_frames_ = std::exchange(o.last_frames_, nullptr);
  last_dirty_ = o.last_dirty_;
  fd_ = std::exchange(o.fd_, -1);
  dir_ = std::move(o.dir_);
  return *this;
}

FrameStore::~FrameStore() {
  if (fd_ >= 0) ::close(fd_);
}

void FrameStore::push_back(const OutputFrame& f) {
  ++n_;
  (*this)[n_ - 1] = f;
}

std::vector<OutputFrame> FrameStore::to_vector() const {
  std::vector<OutputFrame> out;
  out.reserve(n_);
  for (size_t i = 0; i < n_; ++i) out.push_back((*this)[i]);
  return out;
}

OutputFrame* FrameStore::slot_of(size_t i, bool write) const {
  const auto block = static_cast<int64_t>(i / limits_.block_frames);
  if (block == last_block_ && (last_dirty_ || !write)) return last_frames_;
  return fetch(static_cast<size_t>(block), write);
}

OutputFrame* FrameStore::fetch(size_t block, bool write) const {
  if (block >= slot_of_block_.size()) {
    slot_of_block_.resize(block + 1, -1);
    on_file_.resize(block + 1, 0);
  }
  int32_t at = slot_of_block_[block];
  if (at < 0) {
    if (limits_.resident_blocks == 0 || slots_.size() < limits_.resident_blocks) {
      Slot s;
      s.frames.reset(new OutputFrame[limits_.block_frames]);
      slots_.push_back(std::move(s));
      at = static_cast<int32_t>(slots_.size() - 1);
    } else {
      // The least recently used block makes room; it goes to the file if it changed.
      at = 0;
      for (size_t k = 1; k < slots_.size(); ++k)
        if (slots_[k].used < slots_[at].used) at = static_cast<int32_t>(k);
      Slot& old = slots_[at];
      if (old.dirty) {
        write_block(old);
        on_file_[old.block] = 1;
      }
      slot_of_block_[old.block] = -1;
    }
    Slot& s = slots_[at];
    s.block = static_cast<int64_t>(block);
    s.dirty = false;
    if (on_file_[block]) read_block(s);
    slot_of_block_[block] = at;
  }
  Slot& s = slots_[at];
  s.used = ++tick_;
  s.dirty |= write;
  last_block_ = static_cast<int64_t>(block);
  last_frames_ = s.frames.get();
  last_dirty_ = s.dirty;
  return last_frames_;
}

void FrameStore::open_file() const {
  std::error_code ec;
  dir_ = std::filesystem::temp_directory_path(ec).string();
  if (ec) {  // TMPDIR names no folder
    const char* env = std::getenv("TMPDIR");
    throw output_error(std::string(env ? env : "TMPDIR") +
                       ": cannot make a temporary file for the dance's frames (not a folder); set TMPDIR to a writable folder");
  }
#ifdef O_TMPFILE
  fd_ = ::open(dir_.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
#endif
  if (fd_ < 0) {
    // No O_TMPFILE on this file system: a named file, unlinked at once.
    std::string name = (std::filesystem::path(dir_) / "dancegraph-frames-XXXXXX").string();
    fd_ = ::mkstemp(name.data());
    if (fd_ >= 0) ::unlink(name.c_str());
  }
  if (fd_ < 0)
    throw output_error(dir_ + ": cannot make a temporary file for the dance's frames (" + std::strerror(errno) +
                       "); set TMPDIR to a writable folder");
}

void FrameStore::write_block(const Slot& s) const {
  if (fd_ < 0) open_file();
  const size_t bytes = limits_.block_frames * sizeof(OutputFrame);
  const auto* p = reinterpret_cast<const char*>(s.frames.get());
  off_t at = static_cast<off_t>(s.block) * static_cast<off_t>(bytes);
  for (size_t done = 0; done < bytes;) {
    const ssize_t w = ::pwrite(fd_, p + done, bytes - done, at + static_cast<off_t>(done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      throw output_error(dir_ + ": writing the dance's frames to a temporary file failed (" +
                         std::string(w < 0 ? std::strerror(errno) : "no space written") + "); set TMPDIR to a folder with room");
    done += static_cast<size_t>(w);
  }
}

void FrameStore::read_block(Slot& s) const {
  const size_t bytes = limits_.block_frames * sizeof(OutputFrame);
  auto* p = reinterpret_cast<char*>(s.frames.get());
  const off_t at = static_cast<off_t>(s.block) * static_cast<off_t>(bytes);
  for (size_t done = 0; done < bytes;) {
    const ssize_t r = ::pread(fd_, p + done, bytes - done, at + static_cast<off_t>(done));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0)
      throw internal_error(dir_ + ": reading the dance's frames back from their temporary file failed (" +
                           std::string(r < 0 ? std::strerror(errno) : "short file") + ")");
    done += static_cast<size_t>(r);
  }
}

std::vector<Pose> joint_positions(const FrameStore& frames) {
  std::vector<Pose> out;
  out.reserve(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) out.push_back(frames[i].joints);
  return out;
}

}  // namespace dg
