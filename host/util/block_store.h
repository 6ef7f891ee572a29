// Records in blocks: all of them in memory up to a limit, and past it in an unlinked temporary file
// with the most recently used blocks in memory. For per-frame data of a long dance that its stages
// walk in order, or within a short distance of the frame they are at (a contact, a blend, a
// smoothing window), or in whole blocks (a scan of the history): a few blocks in memory serve them,
// whatever the dance's length.
//
// A record's reference stays valid until resident_blocks - 1 other blocks have been reached since
// it was taken (at least 3: an expression reaches at most a record, its neighbours and one more
// block). Not for use from two threads at once. The file has no name (O_TMPFILE, else one unlinked
// as soon as it is made), so a killed run leaves nothing behind; it lives in TMPDIR (or /tmp),
// which must be a disk for the memory to stay bounded (a tmpfs holds it in memory).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace dg {

// Records that live in blocks rather than in one array: a view (StridedView) asks the source for
// each record's address.
class RecordSource {
 public:
  virtual const unsigned char* record(size_t i) const = 0;
  virtual size_t records() const = 0;

 protected:
  ~RecordSource() = default;
};

struct BlockLimits {
  size_t block_records = 256;
  size_t resident_blocks = 0;  // 0: every block stays in memory (no file)
  // Room for `records` in memory (at least four blocks); past that, the file.
  static BlockLimits holding(double records) {
    BlockLimits l;
    const double blocks = std::ceil(std::max(0.0, records) / double(l.block_records));
    l.resident_blocks = std::max<size_t>(4, static_cast<size_t>(blocks));
    return l;
  }
};

// The unnamed temporary file behind a BlockStore. `what` names its contents in errors: a full
// disk or no temporary folder is an output error naming the folder.
class BlockFile {
 public:
  explicit BlockFile(std::string what = "records") : what_(std::move(what)) {}
  BlockFile(BlockFile&& o) noexcept : what_(std::move(o.what_)), dir_(std::move(o.dir_)), fd_(std::exchange(o.fd_, -1)) {}
  BlockFile& operator=(BlockFile&& o) noexcept;
  BlockFile(const BlockFile&) = delete;
  BlockFile& operator=(const BlockFile&) = delete;
  ~BlockFile();
  bool is_open() const { return fd_ >= 0; }
  const std::string& what() const { return what_; }
  void write(const void* data, size_t bytes, uint64_t offset);  // opens the file first
  void read(void* data, size_t bytes, uint64_t offset) const;

 private:
  void open();
  std::string what_, dir_;
  int fd_ = -1;
};

template <class T>
class BlockStore final : public RecordSource {
  static_assert(std::is_trivially_copyable_v<T>, "records go to the file as bytes");

 public:
  using Limits = BlockLimits;
  BlockStore() : BlockStore(Limits{}) {}  // every record in memory (not explicit: a member of an aggregate)
  explicit BlockStore(Limits limits, std::string what = "records") : limits_(limits), file_(std::move(what)) {
    if (limits_.block_records == 0) limits_.block_records = 1;
    if (limits_.resident_blocks != 0 && limits_.resident_blocks < 3) limits_.resident_blocks = 3;
  }
  BlockStore(const std::vector<T>& v) : BlockStore() {  // NOLINT: held records are a store in memory
    for (const T& r : v) push_back(r);
  }
  BlockStore(const BlockStore& o) : BlockStore(o.limits_, o.file_.what()) {  // a copy with its own file
    for (size_t i = 0; i < o.size(); ++i) push_back(o[i]);
  }
  BlockStore& operator=(const BlockStore& o) {
    if (this != &o) *this = BlockStore(o);
    return *this;
  }
  BlockStore(BlockStore&& o) noexcept { *this = std::move(o); }
  BlockStore& operator=(BlockStore&& o) noexcept {
    limits_ = o.limits_;
    n_ = std::exchange(o.n_, 0);
    slots_ = std::move(o.slots_);
    slot_of_block_ = std::move(o.slot_of_block_);
    on_file_ = std::move(o.on_file_);
    tick_ = o.tick_;
    last_block_ = std::exchange(o.last_block_, -1);
    last_ = std::exchange(o.last_, nullptr);
    last_dirty_ = o.last_dirty_;
    file_ = std::move(o.file_);
    return *this;
  }
  ~BlockStore() = default;

  size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  void push_back(const T& r) {
    ++n_;
    (*this)[n_ - 1] = r;
  }
  void append(size_t count, const T& r) {
    for (size_t i = 0; i < count; ++i) push_back(r);
  }
  // Grows with value-initialised records, or forgets the records past n (their blocks stay).
  void resize(size_t n) {
    if (n <= n_) n_ = n;
    else append(n - n_, T{});
  }
  // No records (and no file), under the same limits.
  void clear() { *this = BlockStore(limits_, file_.what()); }
  // The records of `v` (or `count` of `r`) in place of this store's, under this store's limits.
  void assign(const std::vector<T>& v) {
    clear();
    for (const T& r : v) push_back(r);
  }
  void assign(size_t count, const T& r) {
    clear();
    append(count, r);
  }
  const T& front() const { return (*this)[0]; }
  const T& back() const { return (*this)[n_ - 1]; }
  T& back() { return (*this)[n_ - 1]; }
  // Record i, read from the file if its block is not in memory. The mutable one marks the block
  // to be written back when it leaves memory.
  T& operator[](size_t i) { return slot_of(i, true)[i % limits_.block_records]; }
  const T& operator[](size_t i) const { return slot_of(i, false)[i % limits_.block_records]; }
  // Block b's records (b * block_records onwards, as many as there are), for a scan a block at a time.
  const T* block(size_t b) const { return slot_of(b * limits_.block_records, false); }
  const Limits& limits() const { return limits_; }
  bool spilled() const { return file_.is_open(); }  // some block has gone to the file
  // Reads in order, for range-for and the standard algorithms (a copy of each record).
  class const_iterator {
   public:
    using iterator_category = std::random_access_iterator_tag;
    using value_type = T;
    using difference_type = std::ptrdiff_t;
    using pointer = const T*;
    using reference = const T&;
    const_iterator(const BlockStore* s, size_t i) : s_(s), i_(i) {}
    const T& operator*() const { return (*s_)[i_]; }
    const T& operator[](difference_type k) const { return (*s_)[i_ + k]; }
    const_iterator& operator++() { return ++i_, *this; }
    const_iterator& operator--() { return --i_, *this; }
    const_iterator operator++(int) { return const_iterator(s_, i_++); }
    const_iterator& operator+=(difference_type k) { return i_ += k, *this; }
    const_iterator& operator-=(difference_type k) { return i_ -= k, *this; }
    friend const_iterator operator+(const_iterator a, difference_type k) { return a += k; }
    friend const_iterator operator-(const_iterator a, difference_type k) { return a -= k; }
    friend difference_type operator-(const_iterator a, const_iterator b) {
      return static_cast<difference_type>(a.i_) - static_cast<difference_type>(b.i_);
    }
    friend bool operator==(const_iterator a, const_iterator b) { return a.i_ == b.i_; }
    friend bool operator!=(const_iterator a, const_iterator b) { return a.i_ != b.i_; }
    friend bool operator<(const_iterator a, const_iterator b) { return a.i_ < b.i_; }

   private:
    const BlockStore* s_;
    size_t i_;
  };
  const_iterator begin() const { return const_iterator(this, 0); }
  const_iterator end() const { return const_iterator(this, n_); }
  // The same records (wherever each store keeps them).
  friend bool operator==(const BlockStore& a, const BlockStore& b) { return a.n_ == b.n_ && std::equal(a.begin(), a.end(), b.begin()); }
  friend bool operator!=(const BlockStore& a, const BlockStore& b) { return !(a == b); }
  std::vector<T> to_vector() const {
    std::vector<T> out;
    out.reserve(n_);
    for (size_t i = 0; i < n_; ++i) out.push_back((*this)[i]);
    return out;
  }

  const unsigned char* record(size_t i) const override { return reinterpret_cast<const unsigned char*>(&(*this)[i]); }
  size_t records() const override { return n_; }

 private:
  struct Slot {
    std::unique_ptr<T[]> records;
    int64_t block = -1;
    bool dirty = false;
    uint64_t used = 0;
  };
  T* slot_of(size_t i, bool write) const {
    const auto b = static_cast<int64_t>(i / limits_.block_records);
    if (b == last_block_ && (last_dirty_ || !write)) return last_;
    return fetch(static_cast<size_t>(b), write);
  }
  size_t block_bytes() const { return limits_.block_records * sizeof(T); }
  T* fetch(size_t b, bool write) const {
    if (b >= slot_of_block_.size()) {
      slot_of_block_.resize(b + 1, -1);
      on_file_.resize(b + 1, 0);
    }
    int32_t at = slot_of_block_[b];
    if (at < 0) {
      if (limits_.resident_blocks == 0 || slots_.size() < limits_.resident_blocks) {
        Slot s;
        s.records.reset(new T[limits_.block_records]);
        slots_.push_back(std::move(s));
        at = static_cast<int32_t>(slots_.size() - 1);
      } else {
        // The least recently used block makes room; it goes to the file if it changed.
        at = 0;
        for (size_t k = 1; k < slots_.size(); ++k)
          if (slots_[k].used < slots_[at].used) at = static_cast<int32_t>(k);
        Slot& old = slots_[at];
        if (old.dirty) {
          file_.write(old.records.get(), block_bytes(), static_cast<uint64_t>(old.block) * block_bytes());
          on_file_[old.block] = 1;
        }
        slot_of_block_[old.block] = -1;
      }
      Slot& s = slots_[at];
      s.block = static_cast<int64_t>(b);
      s.dirty = false;
      if (on_file_[b]) file_.read(s.records.get(), block_bytes(), static_cast<uint64_t>(b) * block_bytes());
      slot_of_block_[b] = at;
    }
    Slot& s = slots_[at];
    s.used = ++tick_;
    s.dirty |= write;
    last_block_ = static_cast<int64_t>(b);
    last_ = s.records.get();
    last_dirty_ = s.dirty;
    return last_;
  }

  Limits limits_;
  size_t n_ = 0;
  // Mutable: reading a record may bring its block in and send another out.
  mutable std::vector<Slot> slots_;
  mutable std::vector<int32_t> slot_of_block_;  // -1: in the file
  mutable std::vector<uint8_t> on_file_;        // the block has been written to the file
  mutable uint64_t tick_ = 0;
  mutable int64_t last_block_ = -1;
  mutable T* last_ = nullptr;
  mutable bool last_dirty_ = false;
  mutable BlockFile file_;
};

}  // namespace dg
