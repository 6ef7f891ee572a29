// Small 1-D signal helpers shared by music and motion analysis.
#pragma once
#include <vector>

namespace dg {

// In-place Gaussian smoothing with standard deviation `sigma` samples (no-op for sigma < 0.3);
// edges are handled by renormalising the truncated kernel.
void gaussian_smooth(std::vector<float>& x, double sigma);
void gaussian_smooth(std::vector<double>& x, double sigma);
// The q-quantile (0..1) of `v` by rank (the element at floor(q (n - 1)) in sorted order); 0 for
// an empty vector.
double percentile(std::vector<double> v, double q);
double percentile(std::vector<float> v, double q);
// In-place centred moving average over 2*half+1 samples (truncated at the edges).
void moving_average(std::vector<float>& x, int half);

}  // namespace dg
