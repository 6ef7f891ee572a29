// The only translation unit that includes VkFFT (see cmake/PatchVkFFT.cmake for why the header
// comes from the build tree).
#include <vkFFT.h>

#include <string>

#include "host/util/error.h"
#include "compute/vulkan/vkfft_plan.h"

namespace dg::vk {

struct FftPlan::Impl {
  VkPhysicalDevice physical;
  VkDevice device;
  VkQueue queue;
  VkCommandPool pool;
  VkFence fence = VK_NULL_HANDLE;  // owned
  VkBuffer buffer;
  uint64_t buffer_bytes;
  VkFFTApplication app{};
  bool initialised = false;
};

FftPlan::FftPlan(const Context& ctx, uint32_t nfft, uint32_t batch, const Buffer& buffer) : impl_(new Impl) {
  Impl& m = *impl_;
  m.physical = ctx.physical_device();
  m.device = ctx.device();
  m.queue = ctx.queue();
  m.pool = ctx.command_pool();
  m.buffer = buffer.handle();
  m.buffer_bytes = buffer.bytes();
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  check(vkCreateFence(m.device, &fi, nullptr, &m.fence), "vkCreateFence (VkFFT)");

  VkFFTConfiguration c{};
  c.FFTdim = 1;
  c.size[0] = nfft;
  c.numberBatches = batch;
  c.performR2C = 1;
  c.physicalDevice = &m.physical;
  c.device = &m.device;
  c.queue = &m.queue;
  c.commandPool = &m.pool;
  c.fence = &m.fence;
  c.buffer = &m.buffer;
  c.bufferSize = &m.buffer_bytes;
  VkFFTResult r = initializeVkFFT(&m.app, c);
  if (r != VKFFT_SUCCESS) {
    vkDestroyFence(m.device, m.fence, nullptr);
    throw device_error("VkFFT: initialisation of a " + std::to_string(nfft) + "-point R2C plan failed: " +
                       "VkFFTResult " + std::to_string(static_cast<int>(r)));
  }
  m.initialised = true;
}

FftPlan::~FftPlan() {
  if (impl_->initialised) deleteVkFFT(&impl_->app);
  if (impl_->fence) vkDestroyFence(impl_->device, impl_->fence, nullptr);
}

void FftPlan::record_forward(VkCommandBuffer cmd) {
  VkFFTLaunchParams lp{};
  lp.commandBuffer = &cmd;
  lp.buffer = &impl_->buffer;
  VkFFTResult r = VkFFTAppend(&impl_->app, -1, &lp);
  if (r != VKFFT_SUCCESS) throw device_error(std::string("VkFFT: recording the forward FFT failed: ") + "VkFFTResult " + std::to_string(static_cast<int>(r)));
}

}  // namespace dg::vk
