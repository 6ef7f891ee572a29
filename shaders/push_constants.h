// The push-constant block of every compute shader, defined once for GLSL and C++: a shader
// defines DG_<NAME>_SHADER before including this file and gets its block as `pc`; the C++ side
// (compute/vulkan/) gets a struct per block, whose layout static_asserts check. Every field is a
// 32-bit unsigned integer, so std430 and C++ lay them out alike: 4 bytes each, in order.
#ifndef DG_SHADERS_PUSH_CONSTANTS_H
#define DG_SHADERS_PUSH_CONSTANTS_H

#ifdef __cplusplus
#include <cstdint>
#define DG_UINT std::uint32_t
#define DG_PUSH_BLOCK(Name, NAME) struct Name
#define DG_PUSH_END(NAME) ;
namespace dg::shaders {
#else
#define DG_UINT uint
#define DG_PUSH_BLOCK(Name, NAME) layout(push_constant) uniform Name
#define DG_PUSH_END(NAME) pc;
#endif

#if defined(__cplusplus) || defined(DG_SIMILARITY_SHADER)
DG_PUSH_BLOCK(SimilarityPush, SIMILARITY) {
  DG_UINT rows_x; DG_UINT rows_y; DG_UINT dim;
} DG_PUSH_END(SIMILARITY)
#endif

#if defined(__cplusplus) || defined(DG_STFT_FRAMES_SHADER)
DG_PUSH_BLOCK(StftFramesPush, STFT_FRAMES) {
  DG_UINT nfft; DG_UINT hop; DG_UINT frames_in_chunk; DG_UINT first_frame; DG_UINT samples; DG_UINT sig_offset;
} DG_PUSH_END(STFT_FRAMES)
#endif

#if defined(__cplusplus) || defined(DG_POWER_SPECTRUM_SHADER)
DG_PUSH_BLOCK(PowerSpectrumPush, POWER_SPECTRUM) {
  DG_UINT nfft; DG_UINT frames_in_chunk;
} DG_PUSH_END(POWER_SPECTRUM)
#endif

#if defined(__cplusplus) || defined(DG_ONSET_SHADER)
DG_PUSH_BLOCK(OnsetPush, ONSET) {
  DG_UINT bins; DG_UINT write_d; DG_UINT row_offset; DG_UINT global_frames; DG_UINT out_first; DG_UINT out_count;
} DG_PUSH_END(ONSET)
#endif

#if defined(__cplusplus) || defined(DG_PATH_SCORE_SHADER)
DG_PUSH_BLOCK(PathScorePush, PATH_SCORE) {
  DG_UINT paths; DG_UINT max_segments; DG_UINT window; DG_UINT with_reuse; DG_UINT with_mood; DG_UINT with_skate;
} DG_PUSH_END(PATH_SCORE)
#endif

#if defined(__cplusplus) || defined(DG_TILE_MAXIMA_SHADER)
DG_PUSH_BLOCK(TileMaximaPush, TILE_MAXIMA) {
  DG_UINT frames; DG_UINT r0; DG_UINT r1; DG_UINT c0; DG_UINT c1; DG_UINT hr0; DG_UINT hc0; DG_UINT cols;
  DG_UINT gap; DG_UINT threshold_bits; DG_UINT capacity;
} DG_PUSH_END(TILE_MAXIMA)
#endif

#ifdef __cplusplus
}  // namespace dg::shaders
#include <cstddef>
// The layouts the shaders use (std430: 4-byte uints in declaration order).
static_assert(sizeof(dg::shaders::SimilarityPush) == 12 && offsetof(dg::shaders::SimilarityPush, dim) == 8);
static_assert(sizeof(dg::shaders::StftFramesPush) == 24 && offsetof(dg::shaders::StftFramesPush, sig_offset) == 20);
static_assert(sizeof(dg::shaders::PowerSpectrumPush) == 8 && offsetof(dg::shaders::PowerSpectrumPush, frames_in_chunk) == 4);
static_assert(sizeof(dg::shaders::OnsetPush) == 24 && offsetof(dg::shaders::OnsetPush, out_count) == 20);
static_assert(sizeof(dg::shaders::PathScorePush) == 24 && offsetof(dg::shaders::PathScorePush, with_skate) == 20);
static_assert(sizeof(dg::shaders::TileMaximaPush) == 44 && offsetof(dg::shaders::TileMaximaPush, capacity) == 40);
#endif
#undef DG_UINT
#undef DG_PUSH_BLOCK
#undef DG_PUSH_END
#endif
