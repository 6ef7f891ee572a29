// A batched in-place real-to-complex FFT plan over one buffer, through VkFFT. Kept behind this
// header so that VkFFT (one huge header) is compiled in exactly one translation unit.
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>

#include "compute/vulkan/context.h"

namespace dg::vk {

class FftPlan {
 public:
  // `buffer` holds `batch` frames of nfft + 2 floats each (VkFFT's padded in-place R2C layout).
  FftPlan(const Context& ctx, uint32_t nfft, uint32_t batch, const Buffer& buffer);
  ~FftPlan();
  FftPlan(const FftPlan&) = delete;
  FftPlan& operator=(const FftPlan&) = delete;
  void record_forward(VkCommandBuffer cmd);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;  // owns the VkFFTApplication and the fence VkFFT plans with
};

}  // namespace dg::vk
