#include "compute/vulkan/context.h"

#include <atomic>
#include <cstdio>
#include <cstring>

#include "host/util/error.h"

// GCC defines __SANITIZE_ADDRESS__ under -fsanitize=address; clang answers __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define DG_ADDRESS_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DG_ADDRESS_SANITIZER 1
#endif
#endif

#if defined(DG_ADDRESS_SANITIZER)
#include <dlfcn.h>
#include <link.h>

#include <string>
#include <vector>
#endif

namespace dg::vk {

namespace {

// LeakSanitizer names a leaked allocation's module only while that module is loaded. The Vulkan
// loader unloads the driver at vkDestroyInstance, so the allocations Mesa's lavapipe keeps for the
// life of the process (22.3.6-1+deb12u2) read "<unknown module>" at exit, and scripts/lsan.supp
// cannot match them. Under AddressSanitizer every library loaded so far stays loaded until exit.
void keep_loaded_libraries_resident() {
#if defined(DG_ADDRESS_SANITIZER)
  std::vector<std::string> names;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* out) {
        if (info->dlpi_name && info->dlpi_name[0]) static_cast<std::vector<std::string>*>(out)->emplace_back(info->dlpi_name);
        return 0;
      },
      &names);
  // dlopen outside the iteration, which holds the loader's lock.
  for (const std::string& n : names) dlopen(n.c_str(), RTLD_LAZY | RTLD_NOLOAD | RTLD_NODELETE);
#endif
}

}  // namespace

std::atomic<int> g_validation_errors{0};
int validation_error_count() { return g_validation_errors.load(); }

std::string result_name(VkResult r) {
  switch (r) {
#define DG_CASE(x) \
  case x:          \
    return #x;
    DG_CASE(VK_SUCCESS) DG_CASE(VK_NOT_READY) DG_CASE(VK_TIMEOUT) DG_CASE(VK_INCOMPLETE)
    DG_CASE(VK_ERROR_OUT_OF_HOST_MEMORY) DG_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    DG_CASE(VK_ERROR_INITIALIZATION_FAILED) DG_CASE(VK_ERROR_DEVICE_LOST) DG_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    DG_CASE(VK_ERROR_LAYER_NOT_PRESENT) DG_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    DG_CASE(VK_ERROR_FEATURE_NOT_PRESENT) DG_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    DG_CASE(VK_ERROR_TOO_MANY_OBJECTS) DG_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED) DG_CASE(VK_ERROR_FRAGMENTED_POOL)
    DG_CASE(VK_ERROR_OUT_OF_POOL_MEMORY) DG_CASE(VK_ERROR_INVALID_SHADER_NV) DG_CASE(VK_ERROR_UNKNOWN)
#undef DG_CASE
    default:
      return "VkResult(" + std::to_string(static_cast<int>(r)) + ")";
  }
}

void check(VkResult r, const char* what) {
  if (r == VK_SUCCESS) return;
  std::string hint;
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    hint = " (is a Vulkan driver installed? on Debian: apt-get install mesa-vulkan-drivers)";
  throw device_error(std::string("Vulkan: ") + what + " failed: " + result_name(r) + hint);
}

namespace {

// Descriptor sets each pipeline's pool holds between two reset_sets(): one per dispatch of a
// recorded sequence (the longest, a split spectrogram, records a few dozen).
constexpr uint32_t kDescriptorSetsPerPipeline = 256;

std::string api_version_string(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
         std::to_string(VK_API_VERSION_PATCH(v));
}

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool layer_available(const char* name) {
  uint32_t n = 0;
  if (vkEnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(n);
  if (vkEnumerateInstanceLayerProperties(&n, layers.data()) != VK_SUCCESS) return false;
  for (auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

VKAPI_ATTR VkBool32 VKAPI_CALL on_validation(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                            VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* data,
                                            void*) {
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    ++g_validation_errors;
    std::fprintf(stderr, "vulkan validation: %s\n", data->pMessage);
  }
  return VK_FALSE;
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
  }
}

int compute_queue_family(VkPhysicalDevice pd) {
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> q(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, q.data());
  for (uint32_t i = 0; i < n; ++i)
    if (q[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return static_cast<int>(i);
  return -1;
}

DeviceInfo describe(VkPhysicalDevice pd, int index) {
  VkPhysicalDeviceSubgroupProperties sub{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props2.pNext = &sub;
  vkGetPhysicalDeviceProperties2(pd, &props2);
  const auto& p = props2.properties;
  DeviceInfo d;
  d.index = index;
  d.name = p.deviceName;
  d.type = type_name(p.deviceType);
  d.hardware = p.deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU || p.deviceType == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU;
  d.api_version = api_version_string(p.apiVersion);
  d.subgroup_size = sub.subgroupSize;
  d.max_storage_buffer_range = p.limits.maxStorageBufferRange;
  d.max_shared_memory = p.limits.maxComputeSharedMemorySize;
  d.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) d.max_workgroup_size[i] = p.limits.maxComputeWorkGroupSize[i];
  d.max_push_constants = p.limits.maxPushConstantsSize;
  d.timestamp_period_ns = p.limits.timestampPeriod;
  d.has_compute_queue = compute_queue_family(pd) >= 0;
  return d;
}

}  // namespace

bool validation_layer_available() { return layer_available(kValidationLayer); }

Instance::Instance(bool validation) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "dancegraph";
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  std::vector<const char*> layers, extensions;
  validation_ = validation && layer_available(kValidationLayer);
  if (validation_) {
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  check(vkCreateInstance(&ci, nullptr, &instance_), "vkCreateInstance");
  keep_loaded_libraries_resident();
  if (validation_) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (create) {
      VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
      mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT;
      mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      mi.pfnUserCallback = on_validation;
      create(instance_, &mi, nullptr, &messenger_);
    }
  }
}

Instance::~Instance() {
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

std::vector<VkPhysicalDevice> Instance::physical_devices() const {
  uint32_t n = 0;
  check(vkEnumeratePhysicalDevices(instance_, &n, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> pds(n);
  if (n) check(vkEnumeratePhysicalDevices(instance_, &n, pds.data()), "vkEnumeratePhysicalDevices");
  return pds;
}

std::vector<DeviceInfo> Instance::devices() const {
  std::vector<DeviceInfo> out;
  auto pds = physical_devices();
  for (size_t i = 0; i < pds.size(); ++i) out.push_back(describe(pds[i], static_cast<int>(i)));
  return out;
}


Context::Context(std::shared_ptr<Instance> instance, int device_index) : instance_(std::move(instance)) {
  auto pds = instance_->physical_devices();
  if (pds.empty()) throw device_error("Vulkan: no physical device found (install mesa-vulkan-drivers for lavapipe)");
  if (device_index < 0) device_index = 0;
  if (device_index >= static_cast<int>(pds.size()))
    throw device_error("Vulkan: --device " + std::to_string(device_index) + " does not exist (there are " +
                       std::to_string(pds.size()) + " devices; see `dancegraph devices`)");
  physical_ = pds[device_index];
  info_ = describe(physical_, device_index);
  const int family = compute_queue_family(physical_);
  if (family < 0) throw device_error("Vulkan: device " + info_.name + " has no compute queue");
  queue_family_ = static_cast<uint32_t>(family);
  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = queue_family_;
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  check(vkCreateDevice(physical_, &di, nullptr, &device_), "vkCreateDevice");
  keep_loaded_libraries_resident();
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pi.queueFamilyIndex = queue_family_;
  check(vkCreateCommandPool(device_, &pi, nullptr, &pool_), "vkCreateCommandPool");
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
}

uint32_t Context::memory_type(uint32_t type_bits, VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred) const {
  int fallback = -1;
  for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const auto flags = memory_.memoryTypes[i].propertyFlags;
    if ((flags & required) != required) continue;
    if ((flags & preferred) == preferred) return i;
    if (fallback < 0) fallback = static_cast<int>(i);
  }
  if (fallback < 0) throw device_error("Vulkan: no host-visible coherent memory type on " + info_.name);
  return static_cast<uint32_t>(fallback);
}

Buffer::Buffer(const Context& ctx, uint64_t bytes) : device_(ctx.device()), bytes_(bytes ? bytes : 4) {
  if (bytes_ > ctx.info().max_storage_buffer_range)
    throw device_error("Vulkan: a buffer of " + std::to_string(bytes_) + " bytes exceeds maxStorageBufferRange (" +
                       std::to_string(ctx.info().max_storage_buffer_range) + ") on " + ctx.info().name);
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = bytes_;
  bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(device_, &bi, nullptr, &buffer_), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_, buffer_, &req);
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  try {
    ai.memoryTypeIndex = ctx.memory_type(req.memoryTypeBits,
                                         VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                                         VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    check(vkAllocateMemory(device_, &ai, nullptr, &memory_), "vkAllocateMemory");
    check(vkBindBufferMemory(device_, buffer_, memory_, 0), "vkBindBufferMemory");
    check(vkMapMemory(device_, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");
  } catch (...) {
    if (memory_) vkFreeMemory(device_, memory_, nullptr);
    vkDestroyBuffer(device_, buffer_, nullptr);
    throw;
  }
}

Buffer::~Buffer() {
  if (mapped_) vkUnmapMemory(device_, memory_);
  if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_) vkFreeMemory(device_, memory_, nullptr);
}

Pipeline::Pipeline(const Context& ctx, std::span<const uint32_t> spirv, uint32_t bindings, uint32_t push_bytes,
                   std::vector<uint32_t> specialization, const char* name)
    : device_(ctx.device()), bindings_(bindings), push_bytes_(push_bytes), name_(name) {
  if (push_bytes > ctx.info().max_push_constants)
    throw device_error(std::string("Vulkan: pipeline ") + name + " needs more push-constant bytes than the device has");
  // Destroy whatever was created if a later step throws.
  struct Guard {
    Pipeline* p;
    bool armed = true;
    ~Guard() {
      if (!armed) return;
      if (p->pool_) vkDestroyDescriptorPool(p->device_, p->pool_, nullptr);
      if (p->pipeline_) vkDestroyPipeline(p->device_, p->pipeline_, nullptr);
      if (p->layout_) vkDestroyPipelineLayout(p->device_, p->layout_, nullptr);
      if (p->set_layout_) vkDestroyDescriptorSetLayout(p->device_, p->set_layout_, nullptr);
      if (p->module_) vkDestroyShaderModule(p->device_, p->module_, nullptr);
    }
  } guard{this};

  VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  mi.codeSize = spirv.size_bytes();
  mi.pCode = spirv.data();
  check(vkCreateShaderModule(device_, &mi, nullptr, &module_), "vkCreateShaderModule");

  std::vector<VkDescriptorSetLayoutBinding> b(bindings);
  for (uint32_t i = 0; i < bindings; ++i) {
    b[i].binding = i;
    b[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    b[i].descriptorCount = 1;
    b[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = bindings;
  li.pBindings = b.data();
  check(vkCreateDescriptorSetLayout(device_, &li, nullptr, &set_layout_), "vkCreateDescriptorSetLayout");

  VkPushConstantRange pr{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes};
  VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &set_layout_;
  pli.pushConstantRangeCount = push_bytes ? 1 : 0;
  pli.pPushConstantRanges = &pr;
  check(vkCreatePipelineLayout(device_, &pli, nullptr, &layout_), "vkCreatePipelineLayout");

  std::vector<VkSpecializationMapEntry> entries(specialization.size());
  for (uint32_t i = 0; i < entries.size(); ++i) entries[i] = {i, i * 4u, 4u};
  VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(), specialization.size() * 4,
                          specialization.data()};
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = module_;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = specialization.empty() ? nullptr : &si;
  ci.layout = layout_;
  check(vkCreateComputePipelines(device_, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline_), "vkCreateComputePipelines");

  VkDescriptorPoolSize ps{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kDescriptorSetsPerPipeline * bindings};
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.maxSets = kDescriptorSetsPerPipeline;
  dpi.poolSizeCount = 1;
  dpi.pPoolSizes = &ps;
  check(vkCreateDescriptorPool(device_, &dpi, nullptr, &pool_), "vkCreateDescriptorPool");
  guard.armed = false;
}

Pipeline::~Pipeline() {
  if (pool_) vkDestroyDescriptorPool(device_, pool_, nullptr);
  if (pipeline_) vkDestroyPipeline(device_, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(device_, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(device_, set_layout_, nullptr);
  if (module_) vkDestroyShaderModule(device_, module_, nullptr);
}

void Pipeline::reset_sets() {
  check(vkResetDescriptorPool(device_, pool_, 0), "vkResetDescriptorPool");
  sets_allocated_ = 0;
}

VkDescriptorSet Pipeline::bind(std::span<const Buffer* const> buffers) {
  if (buffers.size() != bindings_)
    throw device_error(std::string("Vulkan: pipeline ") + name_ + " bound with the wrong number of buffers");
  if (sets_allocated_ >= kDescriptorSetsPerPipeline) throw device_error(std::string("Vulkan: pipeline ") + name_ + " ran out of descriptor sets");
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pool_;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &set_layout_;
  VkDescriptorSet set;
  check(vkAllocateDescriptorSets(device_, &ai, &set), "vkAllocateDescriptorSets");
  ++sets_allocated_;
  std::vector<VkDescriptorBufferInfo> infos(buffers.size());
  std::vector<VkWriteDescriptorSet> writes(buffers.size());
  for (size_t i = 0; i < buffers.size(); ++i) {
    infos[i] = {buffers[i]->handle(), 0, VK_WHOLE_SIZE};
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<uint32_t>(i);
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  vkUpdateDescriptorSets(device_, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
  return set;
}

Recorder::Recorder(const Context& ctx, uint32_t max_timestamps) : ctx_(ctx), max_timestamps_(max_timestamps) {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = ctx.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(ctx.device(), &ai, &cmd_), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (VkResult r = vkCreateFence(ctx.device(), &fi, nullptr, &fence_); r != VK_SUCCESS) {
    vkFreeCommandBuffers(ctx.device(), ctx.command_pool(), 1, &cmd_);
    check(r, "vkCreateFence");
  }
  if (ctx.info().timestamp_period_ns > 0) {
    VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = max_timestamps_;
    if (vkCreateQueryPool(ctx.device(), &qi, nullptr, &queries_) != VK_SUCCESS) queries_ = VK_NULL_HANDLE;
  }
}

Recorder::~Recorder() {
  if (queries_) vkDestroyQueryPool(ctx_.device(), queries_, nullptr);
  if (fence_) vkDestroyFence(ctx_.device(), fence_, nullptr);
  if (cmd_) vkFreeCommandBuffers(ctx_.device(), ctx_.command_pool(), 1, &cmd_);
}

VkCommandBuffer Recorder::begin() {
  check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  if (queries_) vkCmdResetQueryPool(cmd_, queries_, 0, max_timestamps_);
  used_timestamps_ = 0;
  recording_ = true;
  return cmd_;
}

void Recorder::timestamp() {
  if (!queries_ || used_timestamps_ >= max_timestamps_) return;
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, used_timestamps_++);
}

void Recorder::barrier() {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0,
                       nullptr, 0, nullptr);
}

void Recorder::dispatch(Pipeline& p, std::span<const Buffer* const> buffers, const void* push, uint32_t gx, uint32_t gy,
                        uint32_t gz) {
  if (!recording_) begin();
  VkDescriptorSet set = p.bind(buffers);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p.handle());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout(), 0, 1, &set, 0, nullptr);
  if (p.push_bytes()) vkCmdPushConstants(cmd_, p.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, p.push_bytes(), push);
  if (used_timestamps_ == 0) timestamp();
  vkCmdDispatch(cmd_, gx, gy, gz);
  timestamp();
}

double Recorder::run() {
  if (!recording_) return 0;
  // Make shader writes visible to the host's mapped reads.
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0,
                       nullptr);
  check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  recording_ = false;
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  check(vkResetFences(ctx_.device(), 1, &fence_), "vkResetFences");
  check(vkQueueSubmit(ctx_.queue(), 1, &si, fence_), "vkQueueSubmit");
  check(vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  if (!queries_ || used_timestamps_ < 2) return 0;
  std::vector<uint64_t> ts(used_timestamps_);
  check(vkGetQueryPoolResults(ctx_.device(), queries_, 0, used_timestamps_, ts.size() * 8, ts.data(), 8,
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
        "vkGetQueryPoolResults");
  return static_cast<double>(ts.back() - ts.front()) * ctx_.info().timestamp_period_ns * 1e-9;
}

}  // namespace dg::vk
