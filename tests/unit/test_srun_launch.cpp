// Whether MPI_Init would abort for want of srun's PMIx plug-in, on environments written out as
// srun 22.05 sets them (recorded from a task of `srun -n1` and from a batch script on Debian 12's
// Slurm with MpiDefault=none). Reference: what Debian's Open MPI 4.1.4 did in each (abort, start).

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cardiobo/support/comm.hpp"

namespace cardiobo {
namespace {

// A task of `srun -n1` under the plug-in none: Open MPI 4.1.4 aborted in MPI_Init.
const std::vector<std::string> srun_task = {"SLURM_JOB_ID=7",     "SLURM_STEP_ID=1",  "SLURM_STEPID=1",
                                            "SLURM_PROCID=0",     "SLURM_NTASKS=1",   "SLURM_NODELIST=vm",
                                            "SLURM_LOCALID=0",    "SLURM_SRUN_COMM_PORT=34555", "HOME=/root"};

TEST(SrunLaunchProblem, NamesTheFixForAnSrunTaskWithoutPmix) {
  const std::string problem = srun_launch_problem(srun_task, true);
  EXPECT_NE(problem.find("srun --mpi=pmix"), std::string::npos) << problem;
  EXPECT_NE(problem.find("CARDIOBO_SRUN_ARGS=--mpi=pmix"), std::string::npos) << problem;
  EXPECT_EQ(problem.find('\n'), std::string::npos) << "one line: " << problem;
}

TEST(SrunLaunchProblem, SrunsPluginPmi2IsNoPmixEither) {
  std::vector<std::string> pmi2 = srun_task;
  pmi2.insert(pmi2.end(), {"PMI_FD=11", "PMI_JOBID=3.0", "PMI_RANK=0", "PMI_SIZE=1"});
  EXPECT_FALSE(srun_launch_problem(pmi2, true).empty());
}

TEST(SrunLaunchProblem, NoneUnderThePmixPlugin) {
  std::vector<std::string> pmix = srun_task;
  pmix.insert(pmix.end(), {"PMIX_NAMESPACE=slurm.pmix.4.0", "PMIX_RANK=0", "PMIX_VERSION=4.2.2"});
  EXPECT_EQ(srun_launch_problem(pmix, true), "");
}

TEST(SrunLaunchProblem, NoneInTheBatchScriptItself) {
  // The batch step has the job's variables and SLURM_PROCID, but no step id: a singleton starts.
  const std::vector<std::string> batch = {"SLURM_JOB_ID=7", "SLURM_PROCID=0", "SLURM_NTASKS=2",
                                          "SLURM_NODELIST=vm", "SLURM_CPUS_ON_NODE=2"};
  EXPECT_EQ(srun_launch_problem(batch, true), "");
}

TEST(SrunLaunchProblem, NoneOutsideSlurmOrForAnMpiThatStartsWithout) {
  EXPECT_EQ(srun_launch_problem({"HOME=/root", "PATH=/usr/bin"}, true), "");
  EXPECT_EQ(srun_launch_problem(srun_task, false), "");
}

TEST(SrunLaunchProblem, NamesMatchWhole) {
  // A variable whose name only begins with SLURM_STEP_ID is not the step id.
  EXPECT_EQ(srun_launch_problem({"SLURM_STEP_IDS=1", "SLURM_PROCID=0"}, true), "");
  std::vector<std::string> other = srun_task;
  other.push_back("PMIX_RANKS=0");
  EXPECT_FALSE(srun_launch_problem(other, true).empty());
}

}  // namespace
}  // namespace cardiobo
