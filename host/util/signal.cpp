#include "host/util/signal.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace dg {

template <class T>
static void smooth_impl(std::vector<T>& x, double sigma) {
  if (sigma < 0.3 || x.empty()) return;
  const int r = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> k(2 * r + 1);
  for (int i = -r; i <= r; ++i) k[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  std::vector<T> y(x.size());
  const int n = static_cast<int>(x.size());
  for (int t = 0; t < n; ++t) {
    double s = 0, w = 0;
    for (int i = -r; i <= r; ++i) {
      const int u = t + i;
      if (u < 0 || u >= n) continue;
      s += k[i + r] * x[u];
      w += k[i + r];
    }
    y[t] = static_cast<T>(s / w);
  }
  x.swap(y);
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
