// Small 1-D signal helpers shared by music and motion analysis.
#pragma once
#include <cstdint>
#include <vector>

namespace dg {

// In-place Gaussian smoothing with standard deviation `sigma` samples (no-op for sigma < 0.3);
// edges are handled by renormalising the truncated kernel.
void gaussian_smooth(std::vector<float>& x, double sigma);
void gaussian_smooth(std::vector<double>& x, double sigma);
// The kernel's half width, ceil(3 sigma) samples (0: no smoothing).
int gaussian_radius(double sigma);
// Samples [y0, y1) of a series of n samples smoothed as gaussian_smooth does it, from the window
// x of it that starts at sample x0 and covers y0 - r .. y1 + r (r = gaussian_radius, clipped to
// the series): the same values, bit for bit, as smoothing the whole series, for a series too long
// to hold.
std::vector<double> gaussian_smooth_window(const std::vector<double>& x, int64_t x0, int64_t n, int64_t y0, int64_t y1,
                                           double sigma);
// The q-quantile (0..1) of `v` by rank (the element at floor(q (n - 1)) in sorted order); 0 for
// an empty vector.
double percentile(std::vector<double> v, double q);
double percentile(std::vector<float> v, double q);
// In-place centred moving average over 2*half+1 samples (truncated at the edges).
void moving_average(std::vector<float>& x, int half);

}  // namespace dg
