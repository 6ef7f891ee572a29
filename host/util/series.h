// Per-frame series of a dance too long to hold: order statistics of values made on the fly (no
// array of them), and Gaussian smoothing of a series in a BlockStore a block at a time. Both give
// the values their whole-array forms give (rank_percentile's nth_element, gaussian_smooth), bit
// for bit, so a stage that uses them reads the same figures from a store as from a vector.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <vector>

#include "host/util/block_store.h"
#include "host/util/signal.h"

namespace dg {

// The value of rank rank_of(n) (0-based, in ascending order) among the n values `visit` gives,
// visit(emit) calling emit(x) once per value, the same values in the same order at each call.
// Up to 65,536 values are gathered in one pass and selected among (nth_element), as a held array
// would be. Past that, radix selection on the values' order-preserving 64-bit keys: a pass counts
// the next 16 bits of the keys that match the bits chosen so far (65,536 counters), until the
// values left are few enough to gather; two to four passes over the values, none held. 0 when
// there are none. The values are finite; -0 ranks with +0.
inline double order_statistic(const std::function<void(const std::function<void(double)>&)>& visit,
                              const std::function<size_t(size_t)>& rank_of) {
  constexpr size_t kGather = size_t(1) << 16;
  auto key = [](double x) {
    if (x == 0) x = 0;  // -0 is +0
    uint64_t b;
    std::memcpy(&b, &x, sizeof b);
    return (b >> 63) ? ~b : b | (uint64_t(1) << 63);
  };
  uint64_t prefix = 0;  // the chosen top `fixed` bits of the wanted key
  int fixed = 0;
  auto matches = [&](uint64_t k) { return fixed == 0 || (k >> (64 - fixed)) == (prefix >> (64 - fixed)); };
  std::vector<double> few;       // the candidates, while they are few enough
  std::vector<uint64_t> counts;  // else the candidates' next 16 bits, counted
  auto count = [&](uint64_t k) { ++counts[(k >> (48 - fixed)) & 0xFFFF]; };
  size_t n = 0;
  visit([&](double x) {
    ++n;
    if (!counts.empty()) return count(key(x));
    few.push_back(x);
    if (few.size() <= kGather) return;
    counts.assign(size_t(1) << 16, 0);
    for (double v : few) count(key(v));
    std::vector<double>().swap(few);
  });
  if (n == 0) return 0;
  size_t rank = std::min(rank_of(n), n - 1);
  while (!counts.empty()) {
    size_t bucket = 0;
    while (rank >= counts[bucket]) rank -= counts[bucket++];
    const size_t left = counts[bucket];
    prefix |= uint64_t(bucket) << (48 - fixed);
    fixed += 16;
    if (fixed == 64) {  // every bit chosen: the key itself
      const uint64_t b = (prefix >> 63) ? prefix & ~(uint64_t(1) << 63) : ~prefix;
      double x;
      std::memcpy(&x, &b, sizeof x);
      return x;
    }
    if (left <= kGather) {
      counts.clear();
      few.reserve(left);
      visit([&](double x) {
        if (matches(key(x))) few.push_back(x);
      });
      break;
    }
    std::fill(counts.begin(), counts.end(), 0);
    visit([&](double x) {
      const uint64_t k = key(x);
      if (matches(k)) count(k);
    });
  }
  std::nth_element(few.begin(), few.begin() + static_cast<std::ptrdiff_t>(rank), few.end());
  return few[rank];
}

// median_height's rank (n / 2) of the values `visit` gives.
inline double median_of(const std::function<void(const std::function<void(double)>&)>& visit) {
  return order_statistic(visit, [](size_t n) { return n / 2; });
}

// rank_percentile's q-quantile (the value of rank floor(q (n - 1))) of the values `visit` gives.
inline double percentile_of(const std::function<void(const std::function<void(double)>&)>& visit, double q) {
  return order_statistic(visit, [q](size_t n) { return static_cast<size_t>(std::clamp(q, 0.0, 1.0) * double(n - 1)); });
}

// gaussian_smooth of a series in a store: each block from the window of the series within the
// kernel's reach (gaussian_smooth_window), into a new store with the series' limits.
inline void gaussian_smooth(BlockStore<double>& x, double sigma) {
  const int r = gaussian_radius(sigma);
  const auto n = static_cast<int64_t>(x.size());
  if (r == 0 || n == 0) return;
  BlockStore<double> y(x.limits(), "a dance's per-frame figures");
  const auto block = static_cast<int64_t>(x.limits().block_records);
  std::vector<double> window;
  for (int64_t y0 = 0; y0 < n; y0 += block) {
    const int64_t y1 = std::min(n, y0 + block), x0 = std::max<int64_t>(0, y0 - r), x1 = std::min(n, y1 + r);
    window.assign(x.begin() + x0, x.begin() + x1);
    for (double v : gaussian_smooth_window(window, x0, n, y0, y1, sigma)) y.push_back(v);
  }
  x = std::move(y);
}

}  // namespace dg
