// The grid search of AO-RRT's state-cost nearest neighbour returns exactly
// what the linear scan returns (same index, ties to the lowest), over trees
// of growing size, with and without a cost bound, with pruned nodes, with
// clustered nodes, duplicates and samples on cell borders.
#include <gtest/gtest.h>

#include <random>

#include "riskplan/planning/state_cost_nearest.hpp"

using riskplan::dynamics::State;
using riskplan::planning::StateCostNearest;
using riskplan::planning::StateDistanceWeights;

namespace {

State randomState(std::mt19937_64& rng, double W, double H) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  State x;
  x << W * u(rng), H * u(rng), -3.3 + 6.6 * u(rng), -0.2 + 0.8 * u(rng), -1.0 + 2.0 * u(rng);
  return x;
}

void expectSameAsLinear(const StateCostNearest& index, std::mt19937_64& rng, double W, double H, int queries) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int q = 0; q < queries; ++q) {
    const State xs = randomState(rng, W, H);
    const bool bounded = q % 2 == 1;
    const double cs = 10.0 * u(rng);
    ASSERT_EQ(index.nearest(xs, bounded, cs, 0.3), index.nearestLinear(xs, bounded, cs, 0.3))
        << "query " << q << " at size " << index.size();
  }
}

}  // namespace

TEST(StateCostNearest, GridEqualsLinearScanAsTheTreeGrows) {
  for (const StateDistanceWeights w : {StateDistanceWeights{}, StateDistanceWeights{0.0, 0.5, 0.1},
                                       StateDistanceWeights{2.0, 0.0, 0.0}}) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    StateCostNearest index({0.0, 0.0}, {8.0, 6.0}, w);
    for (int n = 1; n <= 20000; ++n) {
      index.add(randomState(rng, 8.0, 6.0), 10.0 * u(rng));
      if (n % 7 == 0) index.prune(static_cast<int>(u(rng) * n));
      if (n == 10 || n == 300 || n == 2000 || n == 20000) expectSameAsLinear(index, rng, 8.0, 6.0, 400);
    }
  }
}

TEST(StateCostNearest, SpeedsOutsideTheBinnedRangeAreStillFound) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  StateCostNearest index({0.0, 0.0}, {8.0, 6.0}, StateDistanceWeights{}, 0.0, 0.1);  // most speeds lie outside
  for (int n = 1; n <= 5000; ++n) index.add(randomState(rng, 8.0, 6.0), 10.0 * u(rng));
  expectSameAsLinear(index, rng, 8.0, 6.0, 1000);
}

TEST(StateCostNearest, ClusteredDuplicatesAndBorders) {
  std::mt19937_64 rng(3);
  StateCostNearest index({0.0, 0.0}, {6.0, 4.0}, StateDistanceWeights{});
  State x;
  for (int i = 0; i < 3000; ++i) {  // a tight cluster with exact duplicates: ties must go to the lowest index
    x << 1.0 + 0.001 * (i % 17), 2.0, 0.1 * (i % 5), 0.2, 0.0;
    index.add(x, 1.0);
  }
  for (int i = 0; i < 3000; ++i) index.add(randomState(rng, 6.0, 4.0), 2.0);
  expectSameAsLinear(index, rng, 6.0, 4.0, 2000);
  for (double px : {0.0, 1.5, 3.0, 6.0}) {  // samples on cell borders and on the box's edges
    x << px, 2.0, 3.14159265358979, 0.0, 0.0;
    EXPECT_EQ(index.nearest(x, false, 0.0, 0.3), index.nearestLinear(x, false, 0.0, 0.3));
  }
}

TEST(StateCostNearest, EverythingPrunedGivesMinusOne) {
  StateCostNearest index({0.0, 0.0}, {6.0, 4.0}, StateDistanceWeights{});
  std::mt19937_64 rng(1);
  for (int i = 0; i < 600; ++i) index.add(randomState(rng, 6.0, 4.0), 1.0);
  for (int i = 0; i < 600; ++i) index.prune(i);
  State x = State::Zero();
  EXPECT_EQ(index.nearest(x, true, 0.5, 0.3), -1);
  EXPECT_EQ(index.nearestLinear(x, true, 0.5, 0.3), -1);
  EXPECT_THROW(index.prune(600), std::invalid_argument);
}
