// Beat snapping: the chosen hand stops land on the beats, measured on the warped poses themselves;
// the warp keeps its speed bound, the dance's ends and length, and the bones' lengths.
#include <gtest/gtest.h>

#include <cstring>

#include <algorithm>
#include <cmath>

#include "assets/demo_motion.h"
#include "assets/demo_song.h"
#include "host/graph/motion_graph.h"
#include "host/io/audio.h"
#include "host/motion/figures.h"
#include "host/motion/motion.h"
#include "host/music/analysis.h"
#include "host/synth/beat_snap.h"
#include "host/synth/footplant.h"
#include "host/synth/pose_sequence.h"
#include "host/util/signal.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

struct DemoDance {
  MotionGraph graph;
  MusicFeatures music;
  Choreography choreo;
  std::vector<OutputFrame> frames;
  std::vector<PosedFrame> posed;  // the same frames with their link directions
};

DemoDance demo_dance() {
  auto cpu = compute::make_cpu_backend();
  DemoDance d;
  MotionLibrary lib;
  for (auto& c : assets::make_demo_motion_library()) lib.clips.push_back(make_motion_clip(c.bvh, c.name, 0, MotionParams{}));
  d.graph = build_motion_graph(std::move(lib), GraphParams{}, MotionParams{}, *cpu);
  auto song = assets::make_demo_song();
  const std::string wav = test::temp_dir("beat-snap") + "/demo.wav";
  write_wav(wav, song.samples, song.sample_rate, song.channels);
  d.music = analyze_music_file(wav, MusicParams{}, *cpu);
  d.choreo = synthesize(d.graph, d.music, SynthParams{}, *cpu);
  d.frames = pose_sequence(d.graph, d.choreo);
  d.posed = posed_sequence(d.graph, d.choreo);
  return d;
}

// The hand stops of a pose sequence, found afresh from its joints as the library finds them.
std::vector<double> hand_stop_times(const std::vector<OutputFrame>& frames) {
  MotionClip c;
  c.fps = 30;
  for (auto& f : frames) c.poses.push_back(f.joints);
  derive_from_poses(c, MotionParams{});
  std::vector<double> t;
  for (auto& kf : c.keyframes)
    for (int f : kf) t.push_back(f / 30.0);
  return t;
}

double distance_to_beats(double t, const std::vector<double>& beats) {
  double d = 1e9;
  for (double b : beats) d = std::min(d, std::abs(b - t));
  return d;
}

// The share of stops within `tol` of a beat.
double on_beat_share(const std::vector<double>& stops, const std::vector<double>& beats, double tol) {
  int n = 0;
  for (double t : stops) n += distance_to_beats(t, beats) <= tol;
  return stops.empty() ? 0 : double(n) / stops.size();
}

TEST(BeatSnap, TheChosenHandStopsLandOnTheBeats) {
  DemoDance d = demo_dance();
  // The beats moved 0.1 s later than the ones the dance was chosen for: every keyframe the search
  // put on a beat is now 3 frames off one, within the snap's reach, and must be carried onto it.
  std::vector<double> beats = d.music.beats;
  for (double& b : beats) b += 0.1;
  const BeatSnap snap = beat_snap(d.graph, d.choreo, beats, d.music.asc_beat, 0.15, 0.2, library_root_speed_limit(d.graph.library));
  ASSERT_GT(snap.keyframes, 10);
  EXPECT_GT(snap.snapped, snap.keyframes / 3) << snap.snapped << " of " << snap.keyframes;
  // Each anchor: a keyframe frame of the unwarped dance shown at its beat's output frame.
  for (size_t k = 1; k + 1 < snap.anchors.size(); ++k) {
    EXPECT_LE(distance_to_beats(snap.anchors[k][0] / 30.0, beats), 1e-9);
    EXPECT_LE(std::abs(snap.anchors[k][0] - snap.anchors[k][1]), 0.15 * 30 + 1e-9);
  }
  const std::vector<OutputFrame> warped = warp_frames(d.posed, snap);
  ASSERT_EQ(warped.size(), d.frames.size());
  // Measured on the poses: the hand stops found afresh sit on the beats more often (within 1.5
  // frames), and by much more than the unwarped dance's do.
  const double before = on_beat_share(hand_stop_times(d.frames), beats, 0.05);
  const double after = on_beat_share(hand_stop_times(warped), beats, 0.05);
  EXPECT_GT(after, before + 0.15) << "before " << before << ", after " << after;
}

// The pipeline warps the frames as PoseStream makes them, holding two: the same frames, bit for
// bit, as the warp of the whole dance held with its link directions, on a warp that lags behind
// the dance (beats 0.1 s later than chosen for) and on one that runs ahead (0.1 s earlier). The
// held poses are those of the stream too.
TEST(BeatSnap, TheStreamedWarpGivesTheHeldDancesFrames) {
  DemoDance d = demo_dance();
  ASSERT_EQ(d.posed.size(), d.frames.size());
  for (size_t i = 0; i < d.frames.size(); ++i) {
    ASSERT_EQ(std::memcmp(d.posed[i].pose.joints.data(), d.frames[i].joints.data(), sizeof(Pose)), 0) << i;
    ASSERT_EQ(std::memcmp(&d.posed[i].pose.body, &d.frames[i].body, sizeof(BodyFrame)), 0) << i;
  }
  for (const double shift : {0.1, -0.1}) {
    std::vector<double> beats = d.music.beats;
    for (double& b : beats) b += shift;
    const BeatSnap snap = beat_snap(d.graph, d.choreo, beats, d.music.asc_beat, 0.15, 0.2, library_root_speed_limit(d.graph.library));
    ASSERT_GT(snap.snapped, 0);
    double furthest = 0;  // behind the dance (> 0) or ahead of it (< 0)
    for (size_t i = 0; i < snap.source.size(); ++i)
      if (std::abs(double(i) - snap.source[i]) > std::abs(furthest)) furthest = double(i) - snap.source[i];
    EXPECT_GT(shift > 0 ? furthest : -furthest, 1.5) << "shift " << shift << ": furthest " << furthest;
    const std::vector<OutputFrame> held = warp_frames(d.posed, snap);
    // Into a store that keeps 3 blocks of 16 frames in memory and the rest in its file.
    const FrameStore streamed = warp_frames(PoseStream(d.graph, d.choreo), snap, FrameStore(BlockLimits{16, 3}));
    ASSERT_TRUE(streamed.spilled());
    ASSERT_EQ(streamed.size(), held.size());
    for (size_t i = 0; i < held.size(); ++i) {
      ASSERT_EQ(std::memcmp(streamed[i].joints.data(), held[i].joints.data(), sizeof(Pose)), 0) << i;
      ASSERT_EQ(std::memcmp(&streamed[i].body, &held[i].body, sizeof(BodyFrame)), 0) << i;
      ASSERT_EQ(streamed[i].mc_stop, held[i].mc_stop) << i;
      ASSERT_EQ(streamed[i].mc_intensity, held[i].mc_intensity) << i;
    }
  }
}

TEST(BeatSnap, TheWarpKeepsItsSpeedBoundTheEndsAndTheBones) {
  DemoDance d = demo_dance();
  const double rate = 0.2;
  const BeatSnap snap = beat_snap(d.graph, d.choreo, d.music.beats, d.music.asc_beat, 0.15, rate, library_root_speed_limit(d.graph.library));
  ASSERT_GT(snap.snapped, 0);
  const auto& s = snap.source;
  ASSERT_EQ(s.size(), d.frames.size());
  EXPECT_EQ(s.front(), 0.0);
  EXPECT_DOUBLE_EQ(s.back(), double(s.size() - 1));
  for (size_t i = 1; i < s.size(); ++i) {
    EXPECT_LE(s[i] - s[i - 1], 1 + rate + 1e-9) << i;
    EXPECT_GE(s[i] - s[i - 1], 1 / (1 + rate) - 1e-9) << i;
  }
  EXPECT_LE(snap.max_rate, 1 + rate + 1e-9);
  const std::vector<OutputFrame> warped = warp_frames(d.posed, snap);
  // Each bone of a warped frame is as long as in the frames it lies between (lengths blend
  // linearly; a joint-position blend would shorten a turning limb).
  for (size_t i = 0; i < warped.size(); ++i) {
    const size_t a = static_cast<size_t>(std::floor(s[i])), b = std::min(a + 1, s.size() - 1);
    for (const Link& l : kModelLinks) {
      const double la = glm::length(d.frames[a].joints[l.to] - d.frames[a].joints[l.from]);
      const double lb = glm::length(d.frames[b].joints[l.to] - d.frames[b].joints[l.from]);
      const double lw = glm::length(warped[i].joints[l.to] - warped[i].joints[l.from]);
      EXPECT_GE(lw, std::min(la, lb) - 1e-9);
      EXPECT_LE(lw, std::max(la, lb) + 1e-9);
    }
  }
  // Contacts follow their frames.
  const FootContacts c = contacts_along(d.graph, d.choreo), wc = warp_contacts(c, snap);
  for (int foot = 0; foot < 2; ++foot)
    for (size_t i = 0; i < s.size(); ++i) EXPECT_EQ(wc[foot][i], c[foot][std::lround(s[i])]);
}

TEST(BeatSnap, ASpeedUpKeepsTheRootWithinTheLimit) {
  DemoDance d = demo_dance();
  const std::vector<Pose> before = joint_positions(d.frames);
  const double h = body_height(before);
  const std::vector<double> v0 = root_speed(before, 30, h);
  // A limit at the 90th percentile of the dance's root speed: some speed-ups of the unlimited warp break it.
  const double limit = percentile(v0, 0.9);
  const BeatSnap free = beat_snap(d.graph, d.choreo, d.music.beats, d.music.asc_beat, 0.15, 0.2, 1e9);
  const BeatSnap held = beat_snap(d.graph, d.choreo, d.music.beats, d.music.asc_beat, 0.15, 0.2, limit);
  ASSERT_GT(free.snapped, held.snapped);
  ASSERT_GT(held.snapped, 0);
  const std::vector<double> v1 = root_speed(joint_positions(warp_frames(d.posed, held)), 30, h);
  // Sped up, the root stays within the limit; elsewhere within the unwarped dance's speed around
  // the frame it shows (2% for the interpolation across an anchor). A root at rest jitters at
  // rounding level, where central differences of a zigzag cancel and those of frames interpolated
  // between its samples do not: speeds under 1e-5 h/s (half a micrometre a frame) are rest.
  const double rest = 1e-5;
  const auto& s = held.source;
  for (size_t i = 1; i + 1 < s.size(); ++i) {
    const size_t a = static_cast<size_t>(std::floor(s[i - 1])), b = std::min(s.size() - 1, static_cast<size_t>(std::ceil(s[i + 1])));
    const double local = *std::max_element(v0.begin() + a, v0.begin() + b + 1);
    const bool sped_up = s[i + 1] - s[i - 1] > 2 + 1e-9;
    EXPECT_LE(v1[i], (sped_up ? std::max(limit, 0.0) : local) * 1.02 + rest) << i;
  }
}

TEST(BeatSnap, OffItChangesNothing) {
  DemoDance d = demo_dance();
  const BeatSnap snap = beat_snap(d.graph, d.choreo, d.music.beats, d.music.asc_beat, 0.0, 0.2, 10.0);
  EXPECT_TRUE(snap.identity());
  const std::vector<OutputFrame> same = warp_frames(d.posed, snap);
  ASSERT_EQ(same.size(), d.frames.size());
  for (size_t i = 0; i < same.size(); ++i)
    for (int j = 0; j < kModelJoints; ++j) EXPECT_EQ(same[i].joints[j], d.frames[i].joints[j]);
  // No beats: nothing to snap to.
  EXPECT_TRUE(beat_snap(d.graph, d.choreo, {}, {}, 0.15, 0.2, 10.0).identity());
}

}  // namespace
}  // namespace dg
