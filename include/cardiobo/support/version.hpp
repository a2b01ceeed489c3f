#pragma once
/// @file support/version.hpp
/// @brief Build facts: version, compiled-in backends, and the embedded default heart config.

namespace cardiobo {

/// @brief The cardiobo version, "MAJOR.MINOR.PATCH".
const char* version_string();
/// @brief The source it was built from: `git describe --always --dirty` at build time (a commit,
///        "-dirty" when the tree had changes), "unknown" when built outside a git checkout.
const char* source_commit();
/// @brief True when the CUDA backend was compiled in.
bool built_with_cuda();
/// @brief True when MPI support was compiled in.
bool built_with_mpi();
/// @brief configs/hearts/patient1.yaml as it was at build time: the default a bare command uses.
const char* embedded_default_heart_config();
/// @brief configs/simulation.yaml as it was at build time: the forward model's defaults.
const char* embedded_default_simulation_config();

}  // namespace cardiobo
