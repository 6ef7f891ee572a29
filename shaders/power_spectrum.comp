#version 450
#extension GL_GOOGLE_include_directive : require
// |X|^2 of VkFFT's in-place R2C output (interleaved complex, nfft/2+1 per padded frame) into the
// dense power spectrogram (kernels.h: SpectrogramOutput), at row offset out_frame0.
layout(local_size_x_id = 0) in;
layout(constant_id = 0) const uint WG = 256;
layout(std430, binding = 0) readonly buffer SpecBuf { float spec[]; };
layout(std430, binding = 1) writeonly buffer PowBuf { float power[]; };
#define DG_POWER_SPECTRUM_SHADER
#include "push_constants.h"

void main() {
  const uint k = gl_GlobalInvocationID.x;
  const uint t = gl_GlobalInvocationID.y;
  const uint bins = pc.nfft / 2 + 1;
  if (k >= bins || t >= pc.frames_in_chunk) return;
  const float re = spec[t * (pc.nfft + 2) + 2 * k];
  const float im = spec[t * (pc.nfft + 2) + 2 * k + 1];
  power[t * bins + k] = re * re + im * im;
}
