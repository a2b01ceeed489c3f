// `mpirun -n 2 cardiobo estimate` against a serial run of the same estimation (the reference):
// rank 0 optimises and the batch's points are split over the ranks. The initial design, the
// iteration structure and the decoded θ do not depend on the rank count; the simulated values do
// in the last float32 bits, because the CPU ensemble simulator's per-field result depends on the
// number of fields in a run (its ECG is an Eigen GEMM over the fields; docs/estimate.md, "MPI").
// f sums 151 × 120 squared float32 residuals, each rounded at ~6e-8 relative, so values agree to
// 1e-5 relative, and the proposals they lead to within 1e-3 of the box width 8 (observed: 1e-6
// and 1e-6). Bit-identical traces need a batch-width-independent simulator (reported open).
// Run as a plain program that launches mpirun itself (label mpi).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

TEST(MpiEstimate, TwoRanksFollowTheSerialTrace) {
  const test::EstimateInputs& in = test::estimate_inputs();
  ASSERT_TRUE(in.ok) << in.log;
  const std::string dir = test::scratch_dir();
  const std::string arguments = " estimate -q " + in.heart + " " + in.vae + " --ecg " + in.measured + test::kShort +
                                " --budget 13 --batch 4 --seed 5 -o ";
  const auto serial = test::run_cardiobo(arguments + dir + "/serial.h5");
  ASSERT_EQ(serial.exit_code, 0) << serial.output;
  // Batches of 4 split 2 + 2, and the initial design of 5 splits 3 + 2.
  const std::string command = std::string(CARDIOBO_MPIRUN) + " " + CARDIOBO_EXECUTABLE + arguments + dir + "/mpi.h5 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_EQ(status, 0) << command;
  const BayesOptState a = test::read_trace(dir + "/serial.h5"), b = test::read_trace(dir + "/mpi.h5");
  ASSERT_EQ(b.evaluations(), 13);
  EXPECT_EQ(a.point_iteration, b.point_iteration);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.points.topRows(5), b.points.topRows(5));  // the initial design: no values involved
  for (long i = 0; i < 13; ++i) {
    EXPECT_NEAR(a.values(i), b.values(i), 1e-5 * std::abs(a.values(i))) << "evaluation " << i;
    EXPECT_LT((a.points.row(i) - b.points.row(i)).cwiseAbs().maxCoeff(), 1e-3) << "evaluation " << i;
  }
  EXPECT_EQ(h5::File::open_read(dir + "/mpi.h5").attribute_int("/meta", "ranks"), 2);
}

}  // namespace
}  // namespace cardiobo
