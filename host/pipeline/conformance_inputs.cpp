#include "host/pipeline/conformance_inputs.h"

#include <filesystem>

#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "host/util/error.h"
#include "host/graph/descriptors.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/motion/motion.h"

namespace dg {

namespace {

compute::RealInput descriptors_of(const std::string& name, MotionLibrary lib) {
  lib.index();
  compute::RealInput r;
  r.name = name;
  r.descriptors = pose_descriptors(lib, GraphParams{}.alpha);
  r.descriptor_rows = lib.frames();
  r.descriptor_dim = kDescriptorDim;
  for (size_t c = 0; c < lib.clips.size(); ++c)
    for (size_t f = 0; f < lib.clips[c].size(); ++f)
      r.clip_end.push_back(static_cast<int32_t>(lib.offset[c] + lib.clips[c].size()));
  // A batch of real paths: windows of 90 frames over the library's clip features.
  compute::OwnedPathScoreInput& p = r.paths;
  for (auto& c : lib.clips)
    for (size_t f = 0; f < c.size(); ++f) {
      p.stop.push_back(static_cast<float>(c.mc_stop[f]));
      p.intensity.push_back(static_cast<float>(c.mc_intensity[f]));
      p.energy.push_back(static_cast<float>(c.energy[f]));
      p.skate.push_back(static_cast<float>(c.foot_skate[f]));
    }
  // A replay penalty of the kind the synthesis gives: large on recently played frames, decaying
  // counts elsewhere.
  for (size_t i = 0; i < p.stop.size(); ++i) p.reuse.push_back(i % 97 < 10 ? 1000.0f : 0.01f * static_cast<float>(i % 7));
  p.window = 90;
  p.max_segments = 3;
  const int64_t n = static_cast<int64_t>(p.stop.size());
  for (int64_t s = 0; s + 3 * 30 < n && p.paths < 2000; s += 7, ++p.paths)
    for (int j = 0; j < 3; ++j) {
      p.seg_offset.push_back(static_cast<int32_t>((s + j * 977) % (n - 30)));
      p.seg_length.push_back(30);
    }
  for (int k = 0; k < p.window; ++k) {
    p.music_beat.push_back(k % 15 == 0 ? 1.0f : 0.0f);
    p.music_intensity.push_back(static_cast<float>(std::sin(k * 0.1)));
    p.music_energy.push_back(static_cast<float>(0.6 + 0.4 * std::cos(k * 0.05)));  // h/s, like the clips' energy
  }
  return r;
}

}  // namespace

std::vector<compute::RealInput> conformance_real_inputs(const std::string& data_dir, bool quick) {
  std::vector<compute::RealInput> out;
  {
    auto song = assets::make_demo_song();
    // The demo song downmixed and decimated by two (44.1 -> 22.05 kHz), as the analysis sees it.
    compute::RealInput r;
    r.name = "demo song";
    const size_t n = song.samples.size() / 2;
    for (size_t i = 0; i + 1 < n; i += 2) r.signal.push_back(0.5f * (song.samples[2 * i] + song.samples[2 * i + 2]));
    if (quick) r.signal.resize(std::min<size_t>(r.signal.size(), 22050 * 10));
    out.push_back(std::move(r));
  }
  {
    MotionLibrary lib;
    MotionParams mp;
    for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, mp));
    out.push_back(descriptors_of("demo motion library", std::move(lib)));
  }
  if (data_dir.empty()) return out;
  namespace fs = std::filesystem;
  const fs::path song = fs::path(data_dir) / "audio_beats/gtzan/pop.00001.wav";
  if (fs::exists(song)) {
    compute::RealInput r;
    r.name = "gtzan/pop.00001.wav";
    r.signal = decode_audio(song.string(), 22050, 1).samples;
    out.push_back(std::move(r));
  }
  const fs::path clips = fs::path(data_dir) / "bvh/cmu_05_dance_cc";
  if (fs::exists(clips)) {
    MotionLibrary lib;
    MotionParams mp;
    int count = 0;
    for (auto& f : find_bvh_files({clips.string()})) {
      if (quick && ++count > 3) break;
      lib.clips.push_back(load_motion_clip(f, mp));
    }
    out.push_back(descriptors_of("bvh/cmu_05_dance_cc", std::move(lib)));
  }
  return out;
}

}  // namespace dg
