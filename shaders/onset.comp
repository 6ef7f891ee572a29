#version 450
#extension GL_GOOGLE_include_directive : require
// Onset components d(t,f) and D(t) (Eq. 3-4; kernels.h: OnsetInput). One invocation per frame;
// D(t) is summed in increasing f, the order the CPU reference uses. The power buffer holds rows
// [row_offset, row_offset + rows) of the spectrogram; this dispatch computes rows
// out_first .. out_first + out_count - 1 of it (a split keeps a one-row halo on each side).
layout(local_size_x_id = 0) in;
layout(constant_id = 0) const uint WG = 64;
layout(std430, binding = 0) readonly buffer PBuf { float p[]; };
layout(std430, binding = 1) writeonly buffer DBuf { float d[]; };
layout(std430, binding = 2) writeonly buffer TBuf { float total[]; };
#define DG_ONSET_SHADER
#include "push_constants.h"

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= pc.out_count) return;
  const uint F = pc.bins;
  const uint r = pc.out_first + i;
  const uint g = pc.row_offset + r;
  if (g == 0 || g + 1 == pc.global_frames) {
    if (pc.write_d != 0)
      for (uint f = 0; f < F; ++f) d[i * F + f] = 0.0;
    total[i] = 0.0;
    return;
  }
  float sum = 0.0;
  for (uint f = 0; f < F; ++f) {
    float pp = p[(r - 1) * F + f];
    if (f > 0) pp = max(pp, p[(r - 1) * F + f - 1]);
    if (f + 1 < F) pp = max(pp, p[(r - 1) * F + f + 1]);
    const float cur = p[r * F + f], nxt = p[(r + 1) * F + f];
    const float v = min(cur, nxt) >= pp ? max(cur, nxt) - pp : 0.0;
    if (pc.write_d != 0) d[i * F + f] = v;
    sum += v;
  }
  total[i] = sum;
}
