// A validity table per kernel contract (in the manner of ozz's job tests): one valid call and
// one row per validate() branch, each naming the branch it expects. Backends check the same
// contract before any work (an internal error), so these rows cover both.
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "compute/kernels.h"

namespace dg::compute {
namespace {

struct Row {
  const char* what;      // the broken rule
  std::string expected;  // a part of validate()'s message; "" = valid
  std::function<std::string()> check;
};

void run_table(const std::vector<Row>& rows) {
  for (const Row& r : rows) {
    const std::string got = r.check();
    if (r.expected.empty()) {
      EXPECT_EQ(got, "") << r.what;
    } else {
      EXPECT_FALSE(got.empty()) << r.what;
      EXPECT_NE(got.find(r.expected), std::string::npos) << r.what << ": got '" << got << "'";
    }
  }
}

TEST(Kernels, SimilarityContract) {
  std::vector<float> x(6 * 4), y(5 * 4), s(6 * 5);
  auto call = [&](int64_t nx, int64_t ny, int dim, size_t xs, size_t ys, size_t ss) {
    return [=, &x, &y, &s] {
      return validate(SimilarityInput{std::span<const float>(x.data(), xs), nx, std::span<const float>(y.data(), ys), ny, dim},
                      SimilarityOutput{std::span<float>(s.data(), ss)});
    };
  };
  run_table({
      {"valid", "", call(6, 5, 4, 24, 20, 30)},
      {"empty is valid", "", call(0, 0, 4, 0, 0, 0)},
      {"dim 0", "dim must be positive", call(6, 5, 0, 24, 20, 30)},
      {"negative rows", "negative row count", call(-1, 5, 4, 24, 20, 30)},
      {"x short", "x is smaller", call(6, 5, 4, 23, 20, 30)},
      {"y short", "y is smaller", call(6, 5, 4, 24, 19, 30)},
      {"s short", "s is smaller", call(6, 5, 4, 24, 20, 29)},
  });
}

TEST(Kernels, SpectrogramContract) {
  std::vector<float> sig(1000), power(10 * 33);
  auto call = [&](int nfft, int hop, int64_t frames, size_t sigs, size_t ps) {
    return [=, &sig, &power] {
      return validate(SpectrogramInput{std::span<const float>(sig.data(), sigs), nfft, hop, frames},
                      SpectrogramOutput{std::span<float>(power.data(), ps)});
    };
  };
  run_table({
      {"valid", "", call(64, 100, 10, 1000, 330)},
      {"frames past the end are zero-padded: only the first sample must exist", "", call(64, 100, 10, 901, 330)},
      {"nfft not a power of two", "power of two", call(60, 100, 10, 1000, 330)},
      {"nfft below 16", "power of two", call(8, 100, 10, 1000, 50)},
      {"hop 0", "hop must be positive", call(64, 0, 10, 1000, 330)},
      {"negative frames", "negative frame count", call(64, 100, -1, 1000, 330)},
      {"signal short", "signal too short", call(64, 100, 10, 900, 330)},
      {"power short", "power is too small", call(64, 100, 10, 1000, 329)},
  });
}

TEST(Kernels, OnsetContract) {
  std::vector<float> power(8 * 5), d(8 * 5), total(8);
  auto call = [&](int64_t frames, int bins, size_t ps, size_t ds, size_t ts) {
    return [=, &power, &d, &total] {
      return validate(OnsetInput{std::span<const float>(power.data(), ps), frames, bins},
                      OnsetOutput{std::span<float>(d.data(), ds), std::span<float>(total.data(), ts)});
    };
  };
  run_table({
      {"valid", "", call(8, 5, 40, 40, 8)},
      {"d may be empty (D(t) alone)", "", call(8, 5, 40, 0, 8)},
      {"bins 0", "bins must be positive", call(8, 0, 40, 40, 8)},
      {"negative frames", "bins must be positive", call(-1, 5, 40, 40, 8)},
      {"power short", "power is smaller", call(8, 5, 39, 40, 8)},
      {"d short", "d is too small", call(8, 5, 40, 39, 8)},
      {"total short", "total is too small", call(8, 5, 40, 40, 7)},
  });
}

TEST(Kernels, PathScoreContract) {
  std::vector<float> stop(100), inten(100), beat(10), mint(10), bs(4), is(4), reuse(100), rs(4), energy(100), menergy(10), ms(4),
      skate(100), ks(4);
  std::vector<int32_t> off(4 * 3, 0), len(4 * 3, 5);
  struct Args {
    int paths = 4, maxseg = 3, window = 10;
    size_t off_n = 12, len_n = 12, stop_n = 100, inten_n = 100, beat_n = 10, mint_n = 10, bs_n = 4, is_n = 4;
    size_t reuse_n = 0, rs_n = 0;  // no replay penalty unless set
    size_t energy_n = 0, menergy_n = 0, ms_n = 0;  // no mood term unless set
    size_t skate_n = 0, ks_n = 0;  // no skate term unless set
    int32_t bad_offset = -2, bad_length = -2;  // >= -1: put into segment 7
  };
  auto call = [&](Args a) {
    return [=, &stop, &inten, &beat, &mint, &bs, &is, &reuse, &rs, &energy, &menergy, &ms, &skate, &ks]() mutable {
      std::vector<int32_t> o = off, l = len;
      if (a.bad_offset > -2) o[7] = a.bad_offset;
      if (a.bad_length > -2) l[7] = a.bad_length;
      PathScoreInput in{std::span<const float>(stop.data(), a.stop_n), std::span<const float>(inten.data(), a.inten_n),
                        std::span<const int32_t>(o.data(), a.off_n), std::span<const int32_t>(l.data(), a.len_n),
                        a.paths, a.maxseg, a.window, std::span<const float>(beat.data(), a.beat_n),
                        std::span<const float>(mint.data(), a.mint_n), std::span<const float>(reuse.data(), a.reuse_n),
                        std::span<const float>(energy.data(), a.energy_n), std::span<const float>(menergy.data(), a.menergy_n),
                        std::span<const float>(skate.data(), a.skate_n)};
      PathScoreOutput out{std::span<float>(bs.data(), a.bs_n), std::span<float>(is.data(), a.is_n),
                          std::span<float>(rs.data(), a.rs_n), std::span<float>(ms.data(), a.ms_n),
                          std::span<float>(ks.data(), a.ks_n)};
      return validate(in, out);
    };
  };
  auto with = [](auto f) {
    Args a;
    f(a);
    return a;
  };
  run_table({
      {"valid", "", call(Args{})},
      {"a segment ending at the timeline's end", "", call(with([](Args& a) { a.bad_offset = 95; }))},
      {"with a replay penalty", "", call(with([](Args& a) { a.reuse_n = 100, a.rs_n = 4; }))},
      {"penalty shorter than the timeline", "reuse and stop differ", call(with([](Args& a) { a.reuse_n = 99, a.rs_n = 4; }))},
      {"penalty without room for its scores", "reuse_score is too small", call(with([](Args& a) { a.reuse_n = 100, a.rs_n = 3; }))},
      {"with the mood term", "", call(with([](Args& a) { a.energy_n = 100, a.menergy_n = 10, a.ms_n = 4; }))},
      {"energy shorter than the timeline", "energy and stop differ", call(with([](Args& a) { a.energy_n = 99, a.menergy_n = 10, a.ms_n = 4; }))},
      {"energy target shorter than the window", "music_energy is shorter", call(with([](Args& a) { a.energy_n = 100, a.menergy_n = 9, a.ms_n = 4; }))},
      {"mood without room for its scores", "mood_score is too small", call(with([](Args& a) { a.energy_n = 100, a.menergy_n = 10, a.ms_n = 3; }))},
      {"with the skate term", "", call(with([](Args& a) { a.skate_n = 100, a.ks_n = 4; }))},
      {"skate shorter than the timeline", "skate and stop differ", call(with([](Args& a) { a.skate_n = 99, a.ks_n = 4; }))},
      {"skate without room for its scores", "skate_score is too small", call(with([](Args& a) { a.skate_n = 100, a.ks_n = 3; }))},
      {"negative paths", "must be positive", call(with([](Args& a) { a.paths = -1; }))},
      {"max_segments 0", "must be positive", call(with([](Args& a) { a.maxseg = 0; }))},
      {"window 0", "must be positive", call(with([](Args& a) { a.window = 0; }))},
      {"offsets short", "segment arrays are too small", call(with([](Args& a) { a.off_n = 11; }))},
      {"lengths short", "segment arrays are too small", call(with([](Args& a) { a.len_n = 11; }))},
      {"stop and intensity differ", "differ in length", call(with([](Args& a) { a.inten_n = 99; }))},
      {"music beat short", "music windows are shorter", call(with([](Args& a) { a.beat_n = 9; }))},
      {"music intensity short", "music windows are shorter", call(with([](Args& a) { a.mint_n = 9; }))},
      {"beat scores short", "outputs are too small", call(with([](Args& a) { a.bs_n = 3; }))},
      {"intensity scores short", "outputs are too small", call(with([](Args& a) { a.is_n = 3; }))},
      {"negative offset", "segment 7 lies outside", call(with([](Args& a) { a.bad_offset = -1; }))},
      {"negative length", "segment 7 lies outside", call(with([](Args& a) { a.bad_length = -1; }))},
      {"past the timeline", "segment 7 lies outside", call(with([](Args& a) { a.bad_offset = 96; }))},
  });
}

}  // namespace
}  // namespace dg::compute
