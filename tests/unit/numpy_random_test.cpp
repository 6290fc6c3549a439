// numpy legacy RandomState compatibility (golden values: numpy 1.24.2, from
// ../shared/reference/crowdnav.md §9.2).
#include "dsarl/world/numpy_random.hpp"

#include <gtest/gtest.h>

namespace dsarl::sim {
namespace {

TEST(NumpyRandom, RandomMatchesNumpyBitForBit) {
  NumpyRandomState rng(1000);
  const double expected[] = {0.65358958546460955, 0.11500694312440574, 0.95028286434902454, 0.48219140142799821,
                             0.87247453518203533};
  for (double e : expected) EXPECT_EQ(rng.random(), e);
}

TEST(NumpyRandom, ChoiceMatchesNumpy) {
  NumpyRandomState rng(1000);
  const unsigned expected[] = {51, 71, 64, 1, 61};
  for (unsigned e : expected) EXPECT_EQ(rng.choice(81), e);
}

TEST(NumpyRandom, UniformMatchesNumpy) {
  NumpyRandomState rng(1000);
  EXPECT_EQ(rng.uniform(0.5, 1.5), 1.1535895854646094);
}

TEST(NumpyRandom, ReseedRestartsTheStream) {
  NumpyRandomState rng(7);
  const double a = rng.random();
  rng.random();
  rng.seed(7);
  EXPECT_EQ(rng.random(), a);
}

TEST(NumpyRandom, ChoiceStaysInRange) {
  NumpyRandomState rng(3);
  for (unsigned n : {1u, 2u, 3u, 80u, 81u, 1000u}) {
    for (int k = 0; k < 2000; ++k) EXPECT_LT(rng.choice(n), n);
  }
}

}  // namespace
}  // namespace dsarl::sim
