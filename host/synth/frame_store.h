// The dance's frames in blocks: all of them in memory up to a limit, and past it in an unlinked
// temporary file with the most recently used blocks in memory. Every stage after the beat snap
// walks the frames in order, or within a short distance of the frame it is at (a contact, a blend,
// a smoothing window), so a few blocks in memory serve it; a three-hour dance's frames are 166 MB,
// and this holds `resident_blocks` x `block_frames` of them whatever the dance's length.
//
// A frame's reference stays valid until resident_blocks - 1 other blocks have been reached since
// it was taken (at least 3: a stage's expression reaches at most the frame, its neighbours and one
// more block). Not for use from two threads at once. The file has no name (O_TMPFILE, else one
// unlinked as soon as it is made), so a killed run leaves nothing behind; it lives in TMPDIR (or
// /tmp), which must be a disk for the memory to stay bounded (a tmpfs holds it in memory).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "host/synth/pose_sequence.h"

namespace dg {

struct FrameStoreLimits {
  size_t block_frames = 256;    // 128 kB of frames
  size_t resident_blocks = 0;   // 0: every block stays in memory (no file)
};

class FrameStore final : public RecordSource {
 public:
  using Limits = FrameStoreLimits;
  // The limits of a dance at `fps` that keeps hold_s seconds of frames in memory (at least four blocks).
  static Limits for_seconds(double hold_s, double fps);

  explicit FrameStore(Limits limits = {});
  FrameStore(const std::vector<OutputFrame>& frames);  // NOLINT: held frames are a store in memory
  FrameStore(const FrameStore& other);                 // a copy with the same limits (its own file)
  FrameStore& operator=(const FrameStore& other);
  FrameStore(FrameStore&&) noexcept;
  FrameStore& operator=(FrameStore&&) noexcept;
  ~FrameStore();

  size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  void push_back(const OutputFrame& f);
  // Frame i, read from the file if its block is not in memory. The mutable one marks the block to
  // be written back when it leaves memory.
  OutputFrame& operator[](size_t i) { return slot_of(i, true)[i % limits_.block_frames]; }
  const OutputFrame& operator[](size_t i) const { return slot_of(i, false)[i % limits_.block_frames]; }
  const Limits& limits() const { return limits_; }
  bool spilled() const { return fd_ >= 0; }  // some block has gone to the file
  std::vector<OutputFrame> to_vector() const;

  const unsigned char* record(size_t i) const override { return reinterpret_cast<const unsigned char*>(&(*this)[i]); }
  size_t records() const override { return n_; }

 private:
  struct Slot {
    std::unique_ptr<OutputFrame[]> frames;
    int64_t block = -1;
    bool dirty = false;
    uint64_t used = 0;
  };
  OutputFrame* slot_of(size_t i, bool write) const;
  OutputFrame* fetch(size_t block, bool write) const;
  void open_file() const;
  void write_block(const Slot& s) const;
  void read_block(Slot& s) const;

  Limits limits_;
  size_t n_ = 0;
  // Mutable: reading a frame may bring its block in and send another out.
  mutable std::vector<Slot> slots_;
  mutable std::vector<int32_t> slot_of_block_;   // -1: in the file
  mutable std::vector<uint8_t> on_file_;         // the block has been written to the file
  mutable uint64_t tick_ = 0;
  mutable int64_t last_block_ = -1;
  mutable OutputFrame* last_frames_ = nullptr;
  mutable bool last_dirty_ = false;
  mutable int fd_ = -1;
  mutable std::string dir_;
};

// The world joint positions of each frame (what the renderer draws), held.
std::vector<Pose> joint_positions(const FrameStore& frames);

}  // namespace dg
