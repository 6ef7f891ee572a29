// Exact beats and bars of a Standard MIDI File, from its tempo map and time signatures, for the
// tests that analyse fluidsynth renders of the shared MIDI files.
#pragma once
#include <string>
#include <vector>

namespace dg::test {

struct MidiTruth {
  std::vector<double> beats, downbeats;  // s, from the first note to the last
  int meter = 4;                         // beats per bar (6/8: 2)
  int subdivision = 2;                   // 3 for compound signatures (6/8, 9/8, 12/8)
  bool one_metre = true;                 // a single time signature throughout
  double length = 0;                     // s, to the last note's end
  double grid_lead_ticks = 0;            // the notes' common offset from the tempo map's grid, which the beats follow
};

// The beat is the quarter note in x/4 and the dotted quarter in compound x/8; a file without a
// time signature is 4/4 (as the SMF standard says). Where nearly all notes sit one offset off the
// tempo map's grid (a sequencer's lead), the beats are moved onto them. Throws std::runtime_error on a malformed file.
MidiTruth read_midi_truth(const std::string& path);

}  // namespace dg::test
