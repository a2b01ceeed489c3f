#pragma once
/// @file simulation_file.hpp
/// @brief θ fields in and simulation results out (docs/file-formats.md): the θ file
///        (cardiobo.theta), infarct specifications, and the simulation file (cardiobo.simulation)
///        with its XDMF.

#include <string>
#include <vector>

#include "cardiobo/backend.hpp"
#include "cardiobo/geometry.hpp"

namespace cardiobo {

constexpr const char* kThetaSchema = "cardiobo.theta";
constexpr const char* kSimulationSchema = "cardiobo.simulation";
constexpr const char* kProblemSchema = "cardiobo.problem";

/// @brief Healthy and infarcted excitability (Aliev & Panfilov θ; DESIGN.md §2.3).
constexpr double kHealthyTheta = 0.15;
constexpr double kInfarctTheta = 0.5;

/// @brief θ of an infarct given as "segments=7,8 theta=0.5" (optionally "healthy=0.15",
///        "layer=endo|epi|all"): the listed AHA segments at θ, the rest healthy. InputError naming
///        the specification for malformed text or a selection without nodes.
Eigen::VectorXd infarct_theta(const Heart& heart, const std::string& specification);

/// @brief Reads θ fields (N×B) from a θ file: /theta of shape N or B×N.
MatrixRM read_theta(const std::string& path, long nodes);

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
