#pragma once
/// @file io/simulation_file.hpp
/// @brief θ fields in and simulation results out (docs/file-formats.md): the θ file
///        (cardiobo.theta), the simulation file (cardiobo.simulation) with its XDMF, and the
///        simulation problem (cardiobo.problem). The θ levels and infarct specifications are in
///        infarct.hpp.

#include <string>
#include <vector>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"

namespace cardiobo {

constexpr const char* kThetaSchema = "cardiobo.theta";
constexpr const char* kSimulationSchema = "cardiobo.simulation";
constexpr const char* kProblemSchema = "cardiobo.problem";

/// @brief Reads θ fields (N×B) for @p heart from any file that holds θ: a θ file (/theta of shape N
///        or B×N), an estimate (/best/theta), a simulation (every field's /fields/B/theta) or a
///        synthesised measurement (/truth/theta). Files that carry a heart identity (estimate,
///        measurement) must be of @p heart; FileError naming the file and dataset otherwise.
MatrixRM read_theta(const std::string& path, const HeartIdentity& heart);

/// @brief Writes θ fields (N×B) as a θ file (B×N on disk), atomically.
void write_theta(const std::string& path, const MatrixRM& theta, const std::string& config_yaml, std::uint64_t seed);

/// @brief Writes a simulation file and its XDMF, atomically: per field b, /fields/<b>/theta,
///        activation_ms, repolarisation_ms, ecg (T×L mV), ecg12 (T×12 mV), u snapshots when
///        recorded; shared /ecg/times_ms, /electrodes/names, /heart/nodes.
void write_simulation(const std::string& path, const Geometry& geometry, const MatrixRM& theta,
                      const SimulationResult& result, const SimulationProblem& problem, const std::string& simulator,
                      const std::string& config_yaml, std::uint64_t seed);

/// @brief Writes a simulation problem (operator, transfer, stimulus, time stepping, model) and the
///        uniform θ its B fields use, atomically, so that an independent implementation
///        (tools/reference/ap_torch.py) can run exactly the benchmark's case.
void write_problem(const std::string& path, const SimulationProblem& problem, long fields, double theta,
                   const std::string& config_yaml, std::uint64_t seed);

}  // namespace cardiobo
