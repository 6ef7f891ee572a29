#version 450
#extension GL_GOOGLE_include_directive : require
// S = X * Y^T (kernels.h: SimilarityInput). Each workgroup computes a (4*WG_Y) x (4*WG_X) tile of
// S; each invocation a 4x4 block with stride WG in both directions, so lanes along
// gl_LocalInvocationID.x read shared memory and store S contiguously. X and Y tiles of TK
// columns are staged in shared memory with contiguous global loads (consecutive lanes read
// consecutive floats of a row).
layout(local_size_x_id = 0, local_size_y_id = 1) in;
layout(constant_id = 0) const uint WG_X = 16;
layout(constant_id = 1) const uint WG_Y = 16;
layout(constant_id = 2) const uint TK = 16;

layout(std430, binding = 0) readonly buffer XBuf { float x[]; };
layout(std430, binding = 1) readonly buffer YBuf { float y[]; };
layout(std430, binding = 2) writeonly buffer SBuf { float s[]; };
#define DG_SIMILARITY_SHADER
#include "push_constants.h"

const uint TILE_R = 4 * WG_Y;
const uint TILE_C = 4 * WG_X;
shared float xs[TK * TILE_R];  // [k][r]
shared float ys[TK * TILE_C];  // [k][c]

void main() {
  const uint tx = gl_LocalInvocationID.x, ty = gl_LocalInvocationID.y;
  const uint tid = ty * WG_X + tx;
  const uint threads = WG_X * WG_Y;
  const uint row0 = gl_WorkGroupID.y * TILE_R;
  const uint col0 = gl_WorkGroupID.x * TILE_C;
  float acc[4][4];
  for (uint i = 0; i < 4; ++i)
    for (uint j = 0; j < 4; ++j) acc[i][j] = 0.0;

  for (uint k0 = 0; k0 < pc.dim; k0 += TK) {
    for (uint idx = tid; idx < TILE_R * TK; idx += threads) {
      const uint r = idx / TK, k = idx % TK;
      const uint gr = row0 + r, gk = k0 + k;
      xs[k * TILE_R + r] = (gr < pc.rows_x && gk < pc.dim) ? x[gr * pc.dim + gk] : 0.0;
    }
    for (uint idx = tid; idx < TILE_C * TK; idx += threads) {
      const uint c = idx / TK, k = idx % TK;
      const uint gc = col0 + c, gk = k0 + k;
      ys[k * TILE_C + c] = (gc < pc.rows_y && gk < pc.dim) ? y[gc * pc.dim + gk] : 0.0;
    }
    barrier();
    for (uint k = 0; k < TK; ++k) {
      float a[4], b[4];
      for (uint i = 0; i < 4; ++i) a[i] = xs[k * TILE_R + ty + i * WG_Y];
      for (uint j = 0; j < 4; ++j) b[j] = ys[k * TILE_C + tx + j * WG_X];
      for (uint i = 0; i < 4; ++i)
        for (uint j = 0; j < 4; ++j) acc[i][j] = fma(a[i], b[j], acc[i][j]);
    }
    barrier();
  }
  for (uint i = 0; i < 4; ++i) {
    const uint r = row0 + ty + i * WG_Y;
    if (r >= pc.rows_x) continue;
    for (uint j = 0; j < 4; ++j) {
      const uint c = col0 + tx + j * WG_X;
      if (c < pc.rows_y) s[r * pc.rows_y + c] = acc[i][j];
    }
  }
}
