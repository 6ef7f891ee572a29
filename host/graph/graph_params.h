// Parameters of the motion-graph build (paper Sec. IV).
#pragma once
#include "compute/backend.h"
#include "host/util/params.h"

namespace dg {

struct GraphParams {
  double alpha = 0.02;        // s^2: weight of the link-velocity term of Eq. 9 (all links)
  double threshold = 16.0;    // Eq. 9 value a pair must reach (the pose term alone is at most 17)
  double min_gap = 1.0;       // s: pairs closer than this within one clip are not transitions
  int max_out = 6;            // transitions kept per source frame (the most similar)
  double max_transition = 1.5;  // s: longest transition considered
  double min_transition = 0.1;  // s
  double omega_percentile = 99.5;  // percentile of link angular speeds taken as "the maximum"
  double stance_tolerance = 0.15;   // h: how far the feet's stance may differ across a transition with both feet planted
  int tile = 0;               // frames per similarity tile side; 0: the backend's preferred tile
  int candidate_factor = 4;   // candidates kept per frame in the similarity pass, x max_out
  static const std::vector<ParamDecl<GraphParams>>& params();
  static const std::vector<ParamRule>& param_rules();
  // The tile side used on a backend: `tile` when set, else the backend's preferred side.
  int tile_side(const compute::BackendTraits& traits) const { return tile > 0 ? tile : traits.preferred_tile; }
};

}  // namespace dg
