// The communicator under `mpirun -n 2` (ctest label mpi). References: closed-form sums over ranks;
// for gathers, the values each rank is known to hold; for the data set spread over ranks, its
// definition sample by sample (generate_sample), which is what a serial run computes.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "cardiobo/support/comm.hpp"
#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/support/version.hpp"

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

TEST(MpiCommunicator, LocalRankCountsTheRanksOfThisHost) {
  // Both ranks of `mpirun -n 2` run on this one host: the host's ranks are the world's, in order.
  const Communicator world = Communicator::world();
  EXPECT_EQ(world.local_rank(), world.rank());
}

TEST(MpiCommunicator, BroadcastCopiesRootValues) {
  const Communicator world = Communicator::world();
  std::vector<double> values{world.is_root() ? 3.25 : -1.0, world.is_root() ? -7.0 : 0.0};
  world.broadcast(values);
  EXPECT_EQ(values[0], 3.25);
  EXPECT_EQ(values[1], -7.0);
  world.barrier();
}

TEST(MpiCommunicator, GatherConcatenatesUnequalSharesInRankOrder) {
  // Rank r holds r + 2 values 100 r + j: the gather must keep rank order and each rank's count.
  const Communicator world = Communicator::world();
  std::vector<std::uint8_t> bytes;
  std::vector<std::int32_t> integers;
  std::vector<double> reals;
  for (int j = 0; j < world.rank() + 2; ++j) {
    bytes.push_back(static_cast<std::uint8_t>(100 * world.rank() + j));
    integers.push_back(-100 * world.rank() - j);
    reals.push_back(100.5 * world.rank() + j);
  }
  world.gather(bytes);
  world.gather(integers);
  world.gather(reals);
  if (!world.is_root()) {
    EXPECT_TRUE(bytes.empty() && integers.empty() && reals.empty());
    return;
  }
  EXPECT_EQ(bytes, (std::vector<std::uint8_t>{0, 1, 100, 101, 102}));
  EXPECT_EQ(integers, (std::vector<std::int32_t>{0, -1, -100, -101, -102}));
  EXPECT_EQ(reals, (std::vector<double>{0.0, 1.0, 100.5, 101.5, 102.5}));
}

TEST(MpiCommunicator, DatasetOverTwoRanksIsTheSerialDataset) {
  // 101 samples: rank 0 makes 50, rank 1 makes 51; rank 0 checks every one against its definition.
  const Communicator world = Communicator::world();
  GeometryConfig config = read_geometry_config(ConfigNode::parse(embedded_default_heart_config(), "<patient1>"), "");
  config.heart.target_nodes = 400;
  const Heart heart = generate_heart(config.heart, config.seed);
  const NeighbourGraph graph = knn_graph(heart.nodes);
  DatasetOptions options;
  options.samples = 101;
  options.seed = 17;
  const InfarctDataset dataset = generate_dataset(heart, graph, options, world);
  if (!world.is_root()) {
    EXPECT_EQ(dataset.samples(), 0);
    return;
  }
  ASSERT_EQ(dataset.samples(), 101);
  for (long s = 0; s < dataset.samples(); ++s) {
    const InfarctSample sample = generate_sample(heart, graph, options, s);
    std::vector<std::uint8_t> mask(static_cast<size_t>(heart.size()), 0);
    for (const auto m : sample.members) mask[static_cast<size_t>(m)] = 1;
    EXPECT_TRUE(std::equal(mask.begin(), mask.end(), dataset.masks.begin() + s * heart.size())) << "sample " << s;
    EXPECT_EQ(dataset.seed_node[static_cast<size_t>(s)], sample.seed_node) << "sample " << s;
    EXPECT_EQ(dataset.family[static_cast<size_t>(s)], static_cast<std::uint8_t>(sample.family)) << "sample " << s;
    EXPECT_EQ(dataset.size_fraction[static_cast<size_t>(s)], sample.size_fraction) << "sample " << s;
    EXPECT_EQ(dataset.dominant_segment[static_cast<size_t>(s)], sample.dominant_segment) << "sample " << s;
    EXPECT_TRUE(dataset.centre_mm.row(s).transpose() == sample.centre_mm) << "sample " << s;
  }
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
