#version 450
#extension GL_GOOGLE_include_directive : require
// Cuts windowed STFT frames out of the signal into VkFFT's in-place R2C layout (each frame
// padded to nfft + 2 floats). Frame t of this chunk is global frame first_frame + t.
layout(local_size_x_id = 0) in;
layout(constant_id = 0) const uint WG = 256;
layout(std430, binding = 0) readonly buffer SigBuf { float sig[]; };
layout(std430, binding = 1) writeonly buffer FrameBuf { float frames[]; };
#define DG_STFT_FRAMES_SHADER
#include "push_constants.h"

void main() {
  const uint i = gl_GlobalInvocationID.x;
  const uint t = gl_GlobalInvocationID.y;
  if (i >= pc.nfft + 2 || t >= pc.frames_in_chunk) return;
  float v = 0.0;
  if (i < pc.nfft) {
    const uint k = (pc.first_frame + t) * pc.hop + i;  // global sample index
    const float w = 0.5 - 0.5 * cos(6.28318530717958647692 * float(i) / float(pc.nfft));
    v = k < pc.samples ? sig[k - pc.sig_offset] * w : 0.0;
  }
  frames[t * (pc.nfft + 2) + i] = v;
}
