// The compute backend: one interface over the kernels of kernels.h, implemented on the CPU
// (reference and fast path) and on Vulkan. Domain code talks only to this header.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "compute/kernels.h"

namespace dg::compute {

// Time spent in the last call of each kernel on the device (Vulkan timestamps) or wall clock (CPU).
struct KernelTiming {
  std::string kernel;
  double seconds = 0;
};

// What the domain code may assume of a backend when it plans work.
struct BackendTraits {
  int preferred_tile = 768;       // similarity tile side (frames) this backend runs best at
  bool concurrent_calls = true;   // kernels may be called from several threads at once
  bool fused_candidates = false;  // the graph build should use tile_maxima (only candidates come back)
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;         // "cpu" or "vulkan"
  virtual std::string device_name() const = 0;  // e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  virtual BackendTraits traits() const = 0;

  // Each throws dg::Error(Usage) when validate() fails and dg::Error(Device) on device failure.
  virtual void similarity(const SimilarityInput& in, SimilarityOutput& out) = 0;
  virtual void spectrogram(const SpectrogramInput& in, SpectrogramOutput& out) = 0;
  virtual void onset(const OnsetInput& in, OnsetOutput& out) = 0;
  virtual void path_score(const PathScoreInput& in, PathScoreOutput& out) = 0;
  virtual void tile_maxima(const TileMaximaInput& in, TileMaximaOutput& out) = 0;

  const std::vector<KernelTiming>& timings() const { return timings_; }

 protected:
  void record_timing(const std::string& kernel, double seconds);
  std::vector<KernelTiming> timings_;
};

enum class BackendChoice { Auto, Cpu, Vulkan };
BackendChoice parse_backend_choice(const std::string& s);  // throws Usage error

struct BackendOptions {
  BackendChoice choice = BackendChoice::Auto;
  int device = -1;            // Vulkan device index; -1: the best hardware GPU (auto) or device 0
  bool validation = false;    // enable VK_LAYER_KHRONOS_validation when installed
  bool quiet = false;         // suppress the one-line fallback notice
  uint64_t max_buffer_bytes = 0;  // 0: the device's maxStorageBufferRange (tests lower it)
};

// auto: Vulkan on a discrete or integrated GPU, else the CPU (one line on stderr says why).
std::unique_ptr<Backend> make_backend(const BackendOptions& options);
std::unique_ptr<Backend> make_cpu_backend();
std::unique_ptr<Backend> make_vulkan_backend(const BackendOptions& options);  // throws Device

}  // namespace dg::compute
