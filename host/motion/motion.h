// Motion analysis (paper Sec. II): clips resampled to one frame rate, the body model per frame,
// hand speeds in the body-centre frame, keyframes at their local minima, MC_stop (Eq. 1) and
// MC_intensity (Eq. 2).
#pragma once
#include <array>
#include <glm/glm.hpp>
#include <map>
#include <string>
#include <vector>

#include "host/io/bvh.h"
#include "host/motion/body_model.h"
#include "host/util/block_store.h"
#include "host/util/params.h"

namespace dg {

struct MotionParams {
  double fps = 30;               // frame rate every clip is resampled to
  double hand_smooth = 0.05;     // s: Gaussian smoothing of the hand speeds
  double keyframe_radius = 0.1;  // s: a keyframe is the slowest frame within this radius
  double sigma1 = 0.1;           // s: Eq. 1 time tolerance around keyframes
  double sigma2 = 0.5;           // s: Eq. 2 spread of the inter-keyframe maximum speed
  // A keyframe is a moving hand that stops (Sec. II-A): a minimum of the smoothed hand speed
  // counts only where the speed rises by stop_prominence within stop_window on both sides and
  // was at least stop_peak_floor before it. Speeds in body heights per second (h/s).
  double stop_prominence = 0.6;   // h/s (about 1 m/s on a 1.7 m dancer: a decisive stop, see motion.cpp)
  double stop_window = 0.5;       // s
  double stop_peak_floor = 0.3;   // h/s (about 0.5 m/s)
  double energy_smooth = 0.25;    // s: Gaussian smoothing of the per-frame motion energy
  // Foot contacts (foot_contacts.h): heights in h, speeds in h/s.
  double contact_height = 0.03, release_height = 0.05;
  double contact_speed = 0.3, release_speed = 0.6;
  double min_contact = 0.1;       // s
  std::string units;             // "" = detect
  std::map<std::string, std::string> mapping;  // user overrides
  static const std::vector<ParamDecl<MotionParams>>& params();
};

using Pose = std::array<glm::dvec3, kModelJoints>;  // world positions, metres, Y up

// Records read in place, without a copy: a vector of them, one member of each record of a vector,
// or one member of each record of a RecordSource (a BlockStore, which holds a long dance's frames,
// 174 MB for three hours, mostly in its file).
template <class T>
class StridedView {
 public:
  StridedView(const std::vector<T>& v)  // NOLINT: a vector is a view of itself
      : base_(reinterpret_cast<const unsigned char*>(v.data())), stride_(sizeof(T)), n_(v.size()) {}
  template <class Record>
  StridedView(const std::vector<Record>& v, T Record::*member)
      : base_(v.empty() ? nullptr : reinterpret_cast<const unsigned char*>(&(v.data()->*member))),
        stride_(sizeof(Record)), n_(v.size()) {}
  StridedView() = default;  // no records
  StridedView(const BlockStore<T>& store)  // NOLINT: so is a store of them
      : source_(&store), n_(store.size()) {}
  // The source's records must be Records; the view holds the source, which must outlive it.
  template <class Record>
  StridedView(const RecordSource& source, T Record::*member)
      : source_(&source), offset_(member_offset(member)), n_(source.records()) {}
  const T& operator[](size_t i) const {
    return *reinterpret_cast<const T*>(source_ ? source_->record(i) + offset_ : base_ + i * stride_);
  }
  size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }

 private:
  template <class Record>
  static size_t member_offset(T Record::*member) {
    const Record r{};
    return static_cast<size_t>(reinterpret_cast<const unsigned char*>(&(r.*member)) - reinterpret_cast<const unsigned char*>(&r));
  }
  const unsigned char* base_ = nullptr;
  size_t stride_ = 0;
  const RecordSource* source_ = nullptr;
  size_t offset_ = 0, n_ = 0;
};
using PoseView = StridedView<Pose>;

struct MotionClip {
  std::string name;   // file name without folder
  std::string path;
  uint64_t content_hash = 0;  // FNV-1a of the file bytes
  BvhClip skeleton;   // hierarchy of the source file (motion cleared)
  SkeletonMapping mapping;
  double source_fps = 0;
  double fps = 30;
  std::vector<Pose> poses;                  // resampled
  std::vector<BodyFrame> frames;            // body-centre frame per pose
  std::vector<std::array<glm::dvec3, kLinks>> links;  // link directions in the body frame
  std::array<double, kLinks> lengths{};     // median link lengths, metres
  std::array<std::vector<double>, 2> hand_speed;      // m/s, smoothed; 0 = left, 1 = right
  std::array<std::vector<int>, 2> keyframes;          // frame indices
  std::array<std::vector<double>, 2> stop_strength;   // per keyframe: the speed it stopped, h/s
  double body_height = 0;                             // h, metres (see body_height())
  std::vector<double> mc_stop, mc_intensity;          // Eq. 1 and 2 per frame
  std::vector<double> energy;  // per frame: mean major-joint speed, h/s, smoothed (figures.h; the mood term)
  std::array<std::vector<uint8_t>, 2> contacts;  // per foot (left, right), per frame: planted
  // Per frame: the horizontal speed of the ankles on the floor but not in contact, summed over
  // the feet, h/s: the skating the footplant cleanup cannot hold (figures.h's foot slide).
  std::vector<double> foot_skate;
  std::array<double, 2> ankle_floor{};  // per foot: the ankle's floor, metres (figures.h)
  std::vector<std::string> warnings;
  size_t size() const { return poses.size(); }
  double duration() const { return poses.empty() ? 0 : (poses.size() - 1) / fps; }
};

MotionClip load_motion_clip(const std::string& path, const MotionParams& params);
// From an already parsed BVH (demo library, tests).
MotionClip make_motion_clip(BvhClip bvh, const std::string& name, uint64_t hash, const MotionParams& params);
// A skeleton to put dances on (`--skeleton`): a BVH file's hierarchy and rest pose (any motion in
// it is ignored), mapped onto the body model by name (params.mapping overrides) like a clip, with
// its body height h at rest. Throws dg::Error(Input) naming the file and what is missing.
MotionClip load_rig(const std::string& path, const MotionParams& params);
// The body height of a skeleton in its rest pose (metres): what two skeletons' sizes compare by.
double rest_body_height(const BvhClip& skeleton, const SkeletonMapping& mapping);
// Recomputes body frames, link directions and lengths, then the features, from clip.poses.
void derive_from_poses(MotionClip& clip, const MotionParams& params);
// The body height h of a motion: the median over frames of the head's height above the lowest
// of the major joints: the hips (thigh roots), knees, ankles, elbows, wrists and head (metres).
double body_height(PoseView poses);
// One frame's part of it (the head above the lowest major joint), and their median.
double standing_height(const Pose& pose);
double median_height(std::vector<double> heights);
// Recomputes hand speeds, keyframes and the two features from clip.poses.
void compute_motion_features(MotionClip& clip, const MotionParams& params);

// Where each hand stops (Sec. II-A), as compute_motion_features finds it: per hand (0 = left), the
// speed in the body-centre frame (m/s, smoothed), the keyframes and the speed each stopped from
// (h/s). For motion that is not a clip (the dance, read in place); `h` is its body height.
struct HandStops {
  std::array<std::vector<double>, 2> speed, strength;
  std::array<std::vector<int>, 2> keyframes;
};
HandStops hand_stops(PoseView poses, StridedView<BodyFrame> frames, double fps, double h, const MotionParams& params);
// The same keyframes, the speeds held in BlockStores with `limits` (a dance's, frame_store.h).
std::array<std::vector<int>, 2> hand_keyframes(PoseView poses, StridedView<BodyFrame> frames, double fps, double h,
                                               const MotionParams& params, const BlockLimits& limits);

// Every .bvh file under the given files and folders (folders recursively, sorted by path).
std::vector<std::string> find_bvh_files(const std::vector<std::string>& inputs);
uint64_t hash_file(const std::string& path);  // throws dg::Error(Input)
uint64_t fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ull);

}  // namespace dg
