// The benchmark problem export (docs/file-formats.md, cardiobo.problem).

#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "io/csr_io.hpp"

namespace cardiobo {

void write_problem(const std::string& path, const SimulationProblem& problem, long fields, double theta,
                   const std::string& config_yaml, std::uint64_t seed) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kProblemSchema, 1, config_yaml, seed);
    write_csr(file, "/diffusion", problem.diffusion);
    file.write_matrix("/transfer", problem.transfer);
    file.write("/stimulus/onset", problem.stimulus.onset);
    file.write("/stimulus/end", problem.stimulus.end);
    file.write("/stimulus/amplitude", problem.stimulus.amplitude);
    const AlievPanfilovParameters& m = problem.model;
    file.create_group("/problem");
    file.set_attribute("/problem", "dt", problem.dt);
  file.set_attribute("/problem", "reaction_substeps", static_cast<std::int64_t>(problem.reaction_substeps));
    file.set_attribute("/problem", "steps", static_cast<std::int64_t>(problem.steps()));
    file.set_attribute("/problem", "steps_per_sample", static_cast<std::int64_t>(problem.steps_per_sample()));
    file.set_attribute("/problem", "fields", static_cast<std::int64_t>(fields));
    file.set_attribute("/problem", "theta", theta);
    file.set_attribute("/problem", "k", m.k);
    file.set_attribute("/problem", "epsilon0", m.epsilon0);
    file.set_attribute("/problem", "mu1", m.mu1);
    file.set_attribute("/problem", "mu2", m.mu2);
    file.set_attribute("/problem", "constant_epsilon", static_cast<std::int64_t>(m.constant_epsilon ? 1 : 0));
    file.set_attribute("/problem", "epsilon_constant", m.epsilon_constant);
    file.set_attribute("/problem", "ms_per_unit", m.ms_per_unit);
    file.close();
  }
  output.commit();
}

}  // namespace cardiobo
