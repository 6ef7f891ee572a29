#include "host/util/signal.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace dg {

int gaussian_radius(double sigma) { return sigma < 0.3 ? 0 : static_cast<int>(std::ceil(3 * sigma)); }

namespace {

// y[t - y0] for t in [y0, y1): the kernel renormalised over the samples inside [0, n), which the
// caller's x holds from x0 on.
template <class T>
void smooth_range(const T* x, int64_t x0, int64_t n, int64_t y0, int64_t y1, double sigma, T* y) {
  const int r = gaussian_radius(sigma);
  std::vector<double> k(2 * r + 1);
  for (int i = -r; i <= r; ++i) k[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (int64_t t = y0; t < y1; ++t) {
    double s = 0, w = 0;
    for (int i = -r; i <= r; ++i) {
      const int64_t u = t + i;
      if (u < 0 || u >= n) continue;
      s += k[i + r] * x[u - x0];
      w += k[i + r];
    }
    y[t - y0] = static_cast<T>(s / w);
  }
}

template <class T>
void smooth_impl(std::vector<T>& x, double sigma) {
  if (gaussian_radius(sigma) == 0 || x.empty()) return;
  std::vector<T> y(x.size());
  const auto n = static_cast<int64_t>(x.size());
  smooth_range(x.data(), 0, n, 0, n, sigma, y.data());
  x.swap(y);
}

}  // namespace

std::vector<double> gaussian_smooth_window(const std::vector<double>& x, int64_t x0, int64_t n, int64_t y0, int64_t y1,
                                           double sigma) {
  if (gaussian_radius(sigma) == 0) return std::vector<double>(x.begin() + (y0 - x0), x.begin() + (y1 - x0));
  std::vector<double> y(static_cast<size_t>(y1 - y0));
  smooth_range(x.data(), x0, n, y0, y1, sigma, y.data());
  return y;
}

void gaussian_smooth(std::vector<float>& x, double sigma) { smooth_impl(x, sigma); }
void gaussian_smooth(std::vector<double>& x, double sigma) { smooth_impl(x, sigma); }

void moving_average(std::vector<float>& x, int half) {
  if (half <= 0 || x.empty()) return;
  const int n = static_cast<int>(x.size());
  std::vector<double> prefix(n + 1, 0.0);
  for (int i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + x[i];
  std::vector<float> y(n);
  for (int t = 0; t < n; ++t) {
    const int a = std::max(0, t - half), b = std::min(n, t + half + 1);
    y[t] = static_cast<float>((prefix[b] - prefix[a]) / (b - a));
  }
  x.swap(y);
}

namespace {
template <typename T>
double rank_percentile(std::vector<T>& v, double q) {
  if (v.empty()) return 0;
  const size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * double(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
}  // namespace

double percentile(std::vector<double> v, double q) { return rank_percentile(v, q); }
double percentile(std::vector<float> v, double q) { return rank_percentile(v, q); }

}  // namespace dg
