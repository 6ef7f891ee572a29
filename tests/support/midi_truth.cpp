#include "tests/support/midi_truth.h"

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <set>
#include <stdexcept>

namespace dg::test {
namespace {

struct Reader {
  const std::vector<uint8_t>& d;
  size_t i;
  const std::string& path;
  uint8_t byte() {
    if (i >= d.size()) throw std::runtime_error(path + ": truncated MIDI file");
    return d[i++];
  }
  uint32_t be(int n) {
    uint32_t v = 0;
    for (int k = 0; k < n; ++k) v = (v << 8) | byte();
    return v;
  }
  uint32_t varlen() {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const uint8_t b = byte();
      v = (v << 7) | (b & 0x7F);
      if (!(b & 0x80)) return v;
    }
    throw std::runtime_error(path + ": bad variable-length quantity");
  }
};

struct TimeSignature { uint64_t tick; int num, den; };

}  // namespace

MidiTruth read_midi_truth(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Reader r{data, 0, path};
  if (data.size() < 14 || std::string(data.begin(), data.begin() + 4) != "MThd") throw std::runtime_error(path + ": not a MIDI file");
  r.i = 4;
  const uint32_t header = r.be(4);
  r.be(2);  // format
  const int tracks = static_cast<int>(r.be(2));
  const uint32_t division = r.be(2);
  if (division & 0x8000) throw std::runtime_error(path + ": SMPTE time division is not supported");
  r.i = 8 + header;
  std::vector<std::pair<uint64_t, uint32_t>> tempos;  // (tick, microseconds per quarter)
  std::vector<TimeSignature> sigs;
  uint64_t first_note = UINT64_MAX, last_tick = 0;
  for (int t = 0; t < tracks; ++t) {
    if (r.be(4) != 0x4D54726B) throw std::runtime_error(path + ": missing track chunk");
    const uint32_t length = r.be(4);
    const size_t end = r.i + length;
    uint64_t tick = 0;
    uint8_t status = 0;
    while (r.i < end) {
      tick += r.varlen();
      uint8_t b = r.byte();
      if (b == 0xFF) {
        const uint8_t kind = r.byte();
        const uint32_t len = r.varlen();
        const size_t body = r.i;
        if (kind == 0x51 && len >= 3) tempos.push_back({tick, (uint32_t(data[body]) << 16) | (data[body + 1] << 8) | data[body + 2]});
        if (kind == 0x58 && len >= 2) sigs.push_back({tick, data[body], 1 << data[body + 1]});
        r.i = body + len;
      } else if (b == 0xF0 || b == 0xF7) {
        r.i += r.varlen();
      } else {
        if (b & 0x80) status = b, b = r.byte();
        const int hi = status & 0xF0;
        const uint8_t second = (hi == 0xC0 || hi == 0xD0) ? 0 : r.byte();
        if (hi == 0x90 && second > 0) first_note = std::min(first_note, tick);
        if (hi == 0x80 || hi == 0x90) last_tick = std::max(last_tick, tick);
      }
    }
    r.i = end;
  }
  if (r.i > data.size()) throw std::runtime_error(path + ": truncated MIDI file");
  if (first_note == UINT64_MAX) throw std::runtime_error(path + ": no notes");
  std::stable_sort(tempos.begin(), tempos.end(), [](auto& a, auto& b) { return a.first < b.first; });
  if (tempos.empty() || tempos.front().first > 0) tempos.insert(tempos.begin(), {0, 500000});
  std::stable_sort(sigs.begin(), sigs.end(), [](auto& a, auto& b) { return a.tick < b.tick; });
  if (sigs.empty() || sigs.front().tick > 0) sigs.insert(sigs.begin(), {0, 4, 4});
  auto seconds = [&](uint64_t tick) {
    double s = 0;
    uint64_t at = 0;
    uint32_t us = tempos.front().second;
    for (auto& [tk, u] : tempos) {
      if (tk >= tick) break;
      s += double(tk - at) * us / division / 1e6;
      at = tk, us = u;
    }
    return s + double(tick - at) * us / division / 1e6;
  };
  MidiTruth truth;
  std::set<std::pair<int, int>> metres;
  for (size_t k = 0; k < sigs.size(); ++k) {
    const uint64_t stop = k + 1 < sigs.size() ? sigs[k + 1].tick : last_tick + 1;
    const bool compound = sigs[k].den == 8 && sigs[k].num % 3 == 0 && sigs[k].num > 3;
    const uint64_t beat = uint64_t(division) * 4 / sigs[k].den * (compound ? 3 : 1);
    const int per_bar = compound ? sigs[k].num / 3 : sigs[k].num;
    metres.insert({per_bar, compound ? 3 : 2});
    int n = 0;
    for (uint64_t tick = sigs[k].tick; tick < stop; tick += beat, ++n) {
      if (tick + beat / 4 < first_note || tick > last_tick) continue;
      truth.beats.push_back(seconds(tick));
      if (n % per_bar == 0) truth.downbeats.push_back(seconds(tick));
    }
  }
  truth.meter = metres.begin()->first;
  truth.subdivision = metres.begin()->second;
  truth.one_metre = metres.size() == 1;
  truth.length = seconds(last_tick);
  return truth;
}

}  // namespace dg::test
