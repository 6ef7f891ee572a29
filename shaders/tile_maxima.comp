#version 450
#extension GL_GOOGLE_include_directive : require
// The candidate transitions of one similarity tile (kernels.h: TileMaximaInput), from the tile's
// similarities with their one-frame halo as similarity.comp left them on the device: one
// invocation per pair (i, j) of the tile tests the eligible range, the threshold and the rows'
// admission bars, and the 8-neighbour local maximum within clips, and appends a survivor to a
// bounded list through an atomic counter. Only that list goes back to the host, which sorts it
// by (i, j): the set does not depend on the order of the appends.
layout(local_size_x_id = 0, local_size_y_id = 1) in;
layout(constant_id = 0) const uint WG_X = 16;
layout(constant_id = 1) const uint WG_Y = 16;

layout(std430, binding = 0) readonly buffer SBuf { float s[]; };
layout(std430, binding = 1) readonly buffer ClipX { int clip_end_x[]; };
layout(std430, binding = 2) readonly buffer ClipY { int clip_end_y[]; };
layout(std430, binding = 3) readonly buffer RowNeed { float row_need[]; };
layout(std430, binding = 4) readonly buffer ColNeed { float col_need[]; };
struct Maximum { uint i; uint j; float v; };
// best_key: the largest eligible similarity, as a key whose unsigned order is the floats' order.
layout(std430, binding = 5) buffer Out { uint count; uint best_key; uint pad1; uint pad2; Maximum maxima[]; };
#define DG_TILE_MAXIMA_SHADER
#include "push_constants.h"

float at(uint i, uint j) { return s[(i - pc.hr0) * pc.cols + (j - pc.hc0)]; }
int cx(uint f) { return clip_end_x[f - pc.hr0]; }
int cy(uint f) { return clip_end_y[f - pc.hc0]; }

void main() {
  const uint j = pc.c0 + gl_GlobalInvocationID.x, i = pc.r0 + gl_GlobalInvocationID.y;
  if (j >= pc.c1 || i >= pc.r1) return;
  // The eligible partners of i: past the diagonal and past the min-gap band of i's own clip.
  uint j0 = max(pc.c0, i + 1);
  if (uint(cx(i)) > i + 1) j0 = max(j0, min(i + max(pc.gap, 1u), uint(cx(i))));
  if (j < j0) return;
  const float v = at(i, j);
  const uint bits = floatBitsToUint(v);
  atomicMax(best_key, (bits & 0x80000000u) != 0u ? ~bits : bits | 0x80000000u);
  const float threshold = uintBitsToFloat(pc.threshold_bits);
  if (!(v >= threshold) || !(v >= min(row_need[i - pc.r0], col_need[j - pc.c0]))) return;
  const bool l_ok = j > 0 && cy(j - 1) == cy(j), r_ok = j + 1 < pc.frames && cy(j + 1) == cy(j);
  if ((l_ok && at(i, j - 1) >= v) || (r_ok && at(i, j + 1) > v)) return;
  if (i > 0 && cx(i - 1) == cx(i)) {
    if (at(i - 1, j) >= v || (l_ok && at(i - 1, j - 1) >= v) || (r_ok && at(i - 1, j + 1) >= v)) return;
  }
  if (i + 1 < pc.frames && cx(i + 1) == cx(i)) {
    if (at(i + 1, j) > v || (l_ok && at(i + 1, j - 1) > v) || (r_ok && at(i + 1, j + 1) > v)) return;
  }
  const uint slot = atomicAdd(count, 1u);
  if (slot < pc.capacity) maxima[slot] = Maximum(i, j, v);
}
