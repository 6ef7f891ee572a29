// Order statistics of values made on the fly, and the smoothing of a series in a store
// (host/util/series.h): the values their whole-array forms give, bit for bit.
#include "host/util/series.h"

#include <gtest/gtest.h>

#include <random>

namespace dg {
namespace {

using Visit = std::function<void(const std::function<void(double)>&)>;

Visit visiting(const std::vector<double>& v, int* passes = nullptr) {
  return [&v, passes](const std::function<void(double)>& emit) {
    if (passes) ++*passes;
    for (double x : v) emit(x);
  };
}

// Series that make the radix passes work: spread values, heavy ties, one value, negatives and
// zeros of both signs, values sharing their top 32 bits, and more values than are gathered.
std::vector<std::vector<double>> awkward_series() {
  std::mt19937_64 rng(5);
  std::vector<std::vector<double>> out;
  std::normal_distribution<double> normal(0, 3);
  std::vector<double> v(200000);
  for (double& x : v) x = normal(rng);
  out.push_back(v);
  for (double& x : v) x = std::floor(x);  // heavy ties
  out.push_back(v);
  out.push_back(std::vector<double>(100000, 1.25));
  out.push_back({-0.0, 0.0, -0.0, 2.0, -3.0});
  std::uniform_int_distribution<uint64_t> low(0, 1u << 20);
  for (double& x : v) x = 1.0 + std::ldexp(double(low(rng)), -52);  // alike in the top 32 bits
  out.push_back(v);
  out.push_back({42.0});
  std::uniform_real_distribution<double> u(-1e30, 1e30);
  v.resize(70000);
  for (double& x : v) x = u(rng);
  out.push_back(v);
  return out;
}

TEST(Series, TheOrderStatisticOfValuesMadeOnTheFlyIsTheSortedArraysInFewPasses) {
  for (const std::vector<double>& v : awkward_series()) {
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    for (double q : {0.0, 0.02, 0.1, 0.5, 0.999, 1.0}) {
      int passes = 0;
      const double got = percentile_of(visiting(v, &passes), q);
      const double want = percentile(v, q);
      EXPECT_EQ(got, want) << "n " << v.size() << " q " << q;
      EXPECT_EQ(got, sorted[static_cast<size_t>(q * double(v.size() - 1))]) << "n " << v.size() << " q " << q;
      EXPECT_LE(passes, 5) << "n " << v.size() << " q " << q;
    }
    const double median = order_statistic(visiting(v), [](size_t n) { return n / 2; });
    EXPECT_EQ(median, sorted[v.size() / 2]);
  }
  EXPECT_EQ(percentile_of(visiting({}), 0.5), 0.0) << "no values";
}

TEST(Series, ASeriesInAStoreSmoothsAsTheVectorDoes) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-5, 5);
  for (double sigma : {0.0, 0.2, 1.0, 7.5, 40.0}) {
    for (size_t n : {size_t{1}, size_t{15}, size_t{16}, size_t{17}, size_t{1000}}) {
      std::vector<double> v(n);
      for (double& x : v) x = u(rng);
      BlockStore<double> store(BlockLimits{16, 3}, "a series");
      store.assign(v);
      gaussian_smooth(v, sigma);
      gaussian_smooth(store, sigma);
      EXPECT_EQ(store.to_vector(), v) << "sigma " << sigma << " n " << n;
      EXPECT_EQ(store.limits().block_records, 16u);
    }
  }
}

}  // namespace
}  // namespace dg
