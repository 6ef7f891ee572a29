#version 450
#extension GL_GOOGLE_include_directive : require
// Batched path scoring, Eq. 11 (beat), the Eq. 12 sum (intensity), the replay penalty, the mood
// term (sum of |energy - target|) and the feet's skate; kernels.h: PathScoreInput.
// One invocation per path walks its segments; the accumulation order matches the CPU reference.
layout(local_size_x_id = 0) in;
layout(constant_id = 0) const uint WG = 64;
layout(std430, binding = 0) readonly buffer StopBuf { float stop_f[]; };
layout(std430, binding = 1) readonly buffer IntBuf { float inten_f[]; };
layout(std430, binding = 2) readonly buffer OffBuf { int seg_offset[]; };
layout(std430, binding = 3) readonly buffer LenBuf { int seg_length[]; };
layout(std430, binding = 4) readonly buffer MusicBuf { float music[]; };  // beat, intensity, energy target: [window] each
layout(std430, binding = 5) writeonly buffer OutBuf { float scores[]; };  // beat, intensity, reuse, mood, skate: [paths] each
layout(std430, binding = 6) readonly buffer ReuseBuf { float reuse_f[]; };  // one entry when with_reuse is 0
layout(std430, binding = 7) readonly buffer EnergyBuf { float energy_f[]; };  // one entry when with_mood is 0
layout(std430, binding = 8) readonly buffer SkateBuf { float skate_f[]; };  // one entry when with_skate is 0
#define DG_PATH_SCORE_SHADER
#include "push_constants.h"

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.paths) return;
  float beat = 0.0, inten = 0.0, reuse = 0.0, mood = 0.0, skate = 0.0;
  uint tau = 0;
  for (uint j = 0; j < pc.max_segments && tau < pc.window; ++j) {
    const int off = seg_offset[p * pc.max_segments + j];
    const int len = seg_length[p * pc.max_segments + j];
    for (int k = 0; k < len && tau < pc.window; ++k, ++tau) {
      beat += stop_f[off + k] * music[tau];
      inten += inten_f[off + k] * music[pc.window + tau];
      if (pc.with_mood != 0) mood += abs(energy_f[off + k] - music[2 * pc.window + tau]);
      if (pc.with_reuse != 0) reuse += reuse_f[off + k];
      if (pc.with_skate != 0) skate += skate_f[off + k];
    }
  }
  scores[p] = beat;
  scores[pc.paths + p] = inten;
  if (pc.with_reuse != 0) scores[2 * pc.paths + p] = reuse;
  if (pc.with_mood != 0) scores[3 * pc.paths + p] = mood;
  if (pc.with_skate != 0) scores[4 * pc.paths + p] = skate;
}
