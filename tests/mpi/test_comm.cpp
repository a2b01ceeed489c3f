// The communicator under `mpirun -n 2` (ctest label mpi). Reference: closed-form sums over ranks.

#include <gtest/gtest.h>

#include <vector>

#include "cardiobo/comm.hpp"

namespace cardiobo {
namespace {

TEST(MpiCommunicator, SeesEveryRankAndSumsAcrossThem) {
  const Communicator world = Communicator::world();
  ASSERT_EQ(world.size(), 2) << "run under mpirun -n 2";
  std::vector<double> values{1.0, static_cast<double>(world.rank()), 0.5 * world.rank()};
  world.sum(values);
  EXPECT_EQ(values[0], 2.0);
  EXPECT_EQ(values[1], 1.0);  // 0 + 1
  EXPECT_EQ(values[2], 0.5);
}

TEST(MpiCommunicator, BroadcastCopiesRootValues) {
  const Communicator world = Communicator::world();
  std::vector<double> values{world.is_root() ? 3.25 : -1.0, world.is_root() ? -7.0 : 0.0};
  world.broadcast(values);
  EXPECT_EQ(values[0], 3.25);
  EXPECT_EQ(values[1], -7.0);
  world.barrier();
}

}  // namespace
}  // namespace cardiobo

int main(int argc, char** argv) {
  cardiobo::MpiSession mpi(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  // Only rank 0 prints, so the log reads like a serial run; every rank's failures still count.
  if (!cardiobo::Communicator::world().is_root()) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int failed = RUN_ALL_TESTS();
  std::vector<double> failures{static_cast<double>(failed)};
  cardiobo::Communicator::world().sum(failures);
  return failures[0] > 0 ? 1 : 0;
}
