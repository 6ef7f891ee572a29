// CPU vs Vulkan (lavapipe here) on every kernel: `ctest -R conformance` selects these.
#include <gtest/gtest.h>

#include <random>

#include "compute/backend.h"
#include "host/util/error.h"
#include "compute/devices.h"
#include "compute/conformance.h"
#include "host/pipeline/conformance_inputs.h"
#include "tests/support/test_support.h"

namespace dg {
namespace {

TEST(conformance, AllKernelsRandomAndReal) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  auto cpu = compute::make_cpu_backend();
  compute::ConformanceOptions o;
  o.quick = true;
  auto rows = compute::run_conformance(*cpu, *vkb, o, conformance_real_inputs(test::data_dir(), o.quick));
  ASSERT_FALSE(rows.empty());
  for (auto& r : rows) EXPECT_TRUE(r.pass()) << r.kernel << " on " << r.inputs << ": " << r.max_error << " > " << r.tolerance;
  std::cout << compute::format_conformance(rows);
  if (compute::validation_layer_available() && std::getenv("DANCEGRAPH_VALIDATION"))
    std::cout << "validation layer on: " << compute::validation_error_count() << " errors\n";
  EXPECT_EQ(compute::validation_error_count(), 0);
}

// Forcing a tiny storage-buffer limit makes every kernel split its inputs and outputs; the
// results must not change.
TEST(conformance, SplitBuffersGiveTheSameResults) {
  auto vkb = test::vulkan_backend_or_skip(64 * 1024);
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  auto cpu = compute::make_cpu_backend();
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0, 1);
  const int64_t nx = 300, ny = 211;
  const int d = 40;
  std::vector<float> x(nx * d), y(ny * d), a(nx * ny), b(nx * ny);
  for (auto& v : x) v = n(rng);
  for (auto& v : y) v = n(rng);
  compute::SimilarityInput in{x, nx, y, ny, d};
  compute::SimilarityOutput oa{a}, ob{b};
  cpu->similarity(in, oa);
  vkb->similarity(in, ob);
  for (size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], 1e-4) << i;

  std::vector<float> sig(40000);
  for (auto& v : sig) v = n(rng);
  const int nfft = 512, hop = 100;
  const int64_t frames = compute::spectrogram_frames(sig.size(), nfft, hop);
  std::vector<float> pa(frames * (nfft / 2 + 1)), pb(pa.size());
  compute::SpectrogramInput si{sig, nfft, hop, frames};
  compute::SpectrogramOutput sa{pa}, sb{pb};
  cpu->spectrogram(si, sa);
  vkb->spectrogram(si, sb);
  for (size_t i = 0; i < pa.size(); ++i) ASSERT_NEAR(pa[i], pb[i], 1e-4 * (1 + std::abs(pa[i]))) << i;

  std::vector<float> ta(frames), tb(frames);
  compute::OnsetInput oi{pa, frames, nfft / 2 + 1};
  compute::OnsetOutput ooa{{}, ta}, oob{{}, tb};
  cpu->onset(oi, ooa);
  vkb->onset(oi, oob);
  for (int64_t t = 0; t < frames; ++t) ASSERT_NEAR(ta[t], tb[t], 1e-5 * (1 + std::abs(ta[t]))) << t;
}

// The streaming analysis calls the spectrogram once per block on one backend, which keeps its
// buffers and VkFFT plan between calls: blocks of other sizes (smaller, then larger, another FFT
// size, another hop) still equal the CPU's, frame for frame.
TEST(conformance, SpectrogramCallsInBlocksReuseTheirPlanCorrectly) {
  auto vkb = test::vulkan_backend_or_skip();
  if (!vkb) GTEST_SKIP() << "no Vulkan device";
  auto cpu = compute::make_cpu_backend();
  std::mt19937 rng(11);
  std::normal_distribution<float> n(0, 1);
  struct Block { size_t samples; int nfft, hop; };
  for (const Block& blk : {Block{30000, 1024, 256}, Block{9000, 1024, 256}, Block{52000, 1024, 256}, Block{20000, 512, 256},
                           Block{20000, 512, 128}, Block{30000, 1024, 256}}) {
    std::vector<float> sig(blk.samples);
    for (auto& v : sig) v = n(rng);
    const int64_t frames = compute::spectrogram_frames(sig.size(), blk.nfft, blk.hop);
    std::vector<float> pa(frames * (blk.nfft / 2 + 1)), pb(pa.size(), -1.0f);
    compute::SpectrogramInput si{sig, blk.nfft, blk.hop, frames};
    compute::SpectrogramOutput sa{pa}, sb{pb};
    cpu->spectrogram(si, sa);
    vkb->spectrogram(si, sb);
    for (size_t i = 0; i < pa.size(); ++i)
      ASSERT_NEAR(pa[i], pb[i], 1e-4 * (1 + std::abs(pa[i]))) << blk.samples << " samples, nfft " << blk.nfft << ": " << i;
  }
}

// A call that breaks a kernel's contract is a bug of the caller: an internal error with its own
// exit code, on both backends, never a crash.
TEST(conformance, ContractViolationIsAnInternalErrorNotACrash) {
  std::vector<float> x(10), s(4);
  compute::SimilarityInput in{x, 2, x, 2, 8};  // needs 16 floats
  compute::SimilarityOutput out{s};
  auto expect_internal = [&](compute::Backend& b) {
    try {
      b.similarity(in, out);
      ADD_FAILURE() << b.name() << ": no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Internal) << b.name() << ": " << e.what();
      EXPECT_EQ(e.exit_code(), 70);
    }
  };
  auto cpu = compute::make_cpu_backend();
  expect_internal(*cpu);
  if (auto vkb = test::vulkan_backend_or_skip()) expect_internal(*vkb);
}

}  // namespace
}  // namespace dg
