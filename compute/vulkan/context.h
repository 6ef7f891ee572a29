// The Vulkan layer: instance and device, buffers, compute pipelines, command recording with
// timestamps. Every handle is owned by exactly one RAII object, noted beside it; nothing here
// asserts or aborts: each failing VkResult becomes a dg::Error(Device) naming the call.
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "compute/devices.h"

namespace dg::vk {

std::string result_name(VkResult r);
// Errors reported by VK_LAYER_KHRONOS_validation since start (0 when the layer is off).
int validation_error_count();
// Whether the layer could be enabled on this machine.
bool validation_layer_available();
void check(VkResult r, const char* what);  // throws dg::Error(Device) unless VK_SUCCESS

using compute::DeviceInfo;  // compute/devices.h: what the rest of the program may see


// Owns the VkInstance (and, when validation is on, the debug messenger).
class Instance {
 public:
  explicit Instance(bool validation);
  ~Instance();
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;
  VkInstance handle() const { return instance_; }
  std::vector<VkPhysicalDevice> physical_devices() const;
  std::vector<DeviceInfo> devices() const;

 private:
  VkInstance instance_ = VK_NULL_HANDLE;                  // owned
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;   // owned, validation only
  bool validation_ = false;
};

// Owns the VkDevice and its command pool; borrows the physical device from Instance.
class Context {
 public:
  Context(std::shared_ptr<Instance> instance, int device_index);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkDevice device() const { return device_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkQueue queue() const { return queue_; }
  VkCommandPool command_pool() const { return pool_; }
  uint32_t queue_family() const { return queue_family_; }
  const DeviceInfo& info() const { return info_; }
  uint32_t memory_type(uint32_t type_bits, VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred) const;

 private:
  std::shared_ptr<Instance> instance_;           // shared: keeps the instance alive
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;   // borrowed from the instance
  VkDevice device_ = VK_NULL_HANDLE;             // owned
  VkQueue queue_ = VK_NULL_HANDLE;               // owned by device_
  VkCommandPool pool_ = VK_NULL_HANDLE;          // owned
  uint32_t queue_family_ = 0;
  DeviceInfo info_;
  VkPhysicalDeviceMemoryProperties memory_{};
};

// A storage buffer in host-visible, coherent memory, persistently mapped. Owns VkBuffer and
// VkDeviceMemory. (Host-visible memory keeps uploads trivial; on a discrete GPU without
// resizable BAR it is system memory, which bounds kernel bandwidth.)
class Buffer {
 public:
  Buffer(const Context& ctx, uint64_t bytes);
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  VkBuffer handle() const { return buffer_; }
  uint64_t bytes() const { return bytes_; }
  void* data() const { return mapped_; }
  template <class T>
  T* as() const { return static_cast<T*>(mapped_); }

 private:
  VkDevice device_;                      // borrowed
  VkBuffer buffer_ = VK_NULL_HANDLE;     // owned
  VkDeviceMemory memory_ = VK_NULL_HANDLE;  // owned
  void* mapped_ = nullptr;
  uint64_t bytes_ = 0;
};

// A compute pipeline from embedded SPIR-V: `bindings` storage buffers at set 0, bindings
// 0..n-1, a push-constant block of push_bytes, and uint32 specialization constants 0..k-1.
// Owns the shader module, descriptor set layout, pipeline layout, pipeline and a descriptor pool.
class Pipeline {
 public:
  Pipeline(const Context& ctx, std::span<const uint32_t> spirv, uint32_t bindings, uint32_t push_bytes,
           std::vector<uint32_t> specialization, const char* name);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;
  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  uint32_t push_bytes() const { return push_bytes_; }
  uint32_t bindings() const { return bindings_; }
  const char* name() const { return name_; }
  // A descriptor set (owned by this pipeline's pool) pointing at the given buffers.
  VkDescriptorSet bind(std::span<const Buffer* const> buffers);
  void reset_sets();

 private:
  VkDevice device_;
  VkShaderModule module_ = VK_NULL_HANDLE;          // owned
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;  // owned
  VkPipelineLayout layout_ = VK_NULL_HANDLE;        // owned
  VkPipeline pipeline_ = VK_NULL_HANDLE;            // owned
  VkDescriptorPool pool_ = VK_NULL_HANDLE;          // owned
  uint32_t bindings_, push_bytes_;
  const char* name_;
  uint32_t sets_allocated_ = 0;
};

// Records a command buffer (record), then submits it and waits (run): the Kompute split.
// Owns its command buffer, fence and timestamp query pool. Timestamps bracket each dispatch.
class Recorder {
 public:
  explicit Recorder(const Context& ctx, uint32_t max_timestamps = 64);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;
  VkCommandBuffer begin();
  void dispatch(Pipeline& p, std::span<const Buffer* const> buffers, const void* push, uint32_t gx, uint32_t gy = 1,
                uint32_t gz = 1);
  void barrier();  // compute-to-compute memory barrier
  void timestamp();
  // Submits, waits, returns the device seconds between the first and last timestamp (0 if none).
  double run();

 private:
  const Context& ctx_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;   // owned (from ctx's pool)
  VkFence fence_ = VK_NULL_HANDLE;         // owned
  VkQueryPool queries_ = VK_NULL_HANDLE;   // owned
  uint32_t max_timestamps_, used_timestamps_ = 0;
  bool recording_ = false;
};

}  // namespace dg::vk
