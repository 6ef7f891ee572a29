#include "tests/support/midi_truth.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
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

// Ticks by which the notes sit off the tempo map's grid, where nearly all share one offset: a
// sequencer may write every note a constant few ticks late (the shared music004: 19-20 ticks of
// 192, 60 ms at 104 BPM), and the music's beat is then where its notes are. The offset is read
// modulo a sixteenth: the one that at least 90 % of the note-ons lie within a tick of (notes
// between the sixteenths, triplets or swing, share none). Under 2 ticks is no lead.
double grid_lead(const std::vector<uint64_t>& note_ticks, uint32_t division) {
  const int q = static_cast<int>(division / 4);
  if (q < 4 || note_ticks.empty()) return 0;
  auto signed_offset = [q](uint64_t tick, int centre) { return (static_cast<int>(tick % q) - centre + q + q / 2) % q - q / 2; };
  size_t best = 0;
  int centre = 0;
  for (int c = 0; c < q; ++c) {
    size_t near = 0;
    for (uint64_t t : note_ticks) near += std::abs(signed_offset(t, c)) <= 1;
    if (near > best) best = near, centre = c;
  }
  if (best < 0.9 * note_ticks.size()) return 0;
  double sum = 0;
  for (uint64_t t : note_ticks)
    if (std::abs(signed_offset(t, centre)) <= 1) sum += signed_offset(t, centre);
  double lead = centre + sum / best;
  if (lead > q / 2.0) lead -= q;
  return std::abs(lead) >= 2 ? lead : 0;
}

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
  std::vector<uint64_t> note_ticks;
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
        if (hi == 0x90 && second > 0) first_note = std::min(first_note, tick), note_ticks.push_back(tick);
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
  MidiTruth truth;
  auto seconds = [&](double tick) {
    double s = 0;
    uint64_t at = 0;
    uint32_t us = tempos.front().second;
    for (auto& [tk, u] : tempos) {
      if (double(tk) >= tick) break;
      s += double(tk - at) * us / division / 1e6;
      at = tk, us = u;
    }
    return s + (tick - double(at)) * us / division / 1e6;
  };
  const double lead = grid_lead(note_ticks, division);
  truth.grid_lead_ticks = lead;
  std::set<std::pair<int, int>> metres;
  for (size_t k = 0; k < sigs.size(); ++k) {
    const uint64_t stop = k + 1 < sigs.size() ? sigs[k + 1].tick : last_tick + 1;
    const bool compound = sigs[k].den == 8 && sigs[k].num % 3 == 0 && sigs[k].num > 3;
    const uint64_t beat = uint64_t(division) * 4 / sigs[k].den * (compound ? 3 : 1);
    const int per_bar = compound ? sigs[k].num / 3 : sigs[k].num;
    metres.insert({per_bar, compound ? 3 : 2});
    int n = 0;
    for (uint64_t tick = sigs[k].tick; tick < stop; tick += beat, ++n) {
      const double at = double(tick) + lead;
      if (at + double(beat / 4) < double(first_note) || at > double(last_tick)) continue;
      truth.beats.push_back(seconds(at));
      if (n % per_bar == 0) truth.downbeats.push_back(seconds(at));
    }
  }
  truth.meter = metres.begin()->first;
  truth.subdivision = metres.begin()->second;
  truth.one_metre = metres.size() == 1;
  truth.length = seconds(last_tick);
  return truth;
}

}  // namespace dg::test
