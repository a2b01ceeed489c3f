#pragma once
/// @file forward/forward_model.hpp
/// @brief The model evaluation M(θ) of the paper put together (docs/simulation.md): the meshfree
///        diffusion operator and the BEM heart-to-torso ECG transfer of a heart file, the stimulus
///        protocol, the stable time step, and the problem the ensemble simulator runs. The
///        prepared operators in the heart file: io/prepared_file.hpp.

#include <functional>
#include <string>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/forward/forward_config.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/forward/meshfree.hpp"

namespace cardiobo {

/// @brief What `cardiobo prepare` computes and stores in the heart file. The diffusion operator is
///        in dimensionless time (D in mm² per model time unit = D[mm²/ms] · ms_per_unit).
struct PreparedHeart {
  SparseMatrixRM stiffness;        ///< K, N×N
  Eigen::VectorXd lumped_mass;     ///< M, mm³
  SparseMatrixRM diffusion;        ///< A = −M⁻¹K, 1/unit
  MatrixRM transfer;               ///< H, L×N: ECG (mV, average-referenced) = H u
  double spectral_radius = 0.0;    ///< ρ(A), 1/unit, by power iteration
  double support_radius_mm = 0.0;
  double ms_per_unit = 12.9;       ///< the time scale A was built with
  ConductivityConfig conductivity; ///< the coefficients used (after calibration)
  long quadrature_points = 0;
  double nonzeros_per_row() const {
    return stiffness.rows() ? static_cast<double>(stiffness.nonZeros()) / stiffness.rows() : 0.0;
  }
};

/// @brief Largest |eigenvalue| of A = −M⁻¹K by power iteration on the symmetric similar matrix
///        M^{-1/2} K M^{-1/2} (its eigenvalues are real and non-negative), to relative 1e-6.
double spectral_radius(const SparseMatrixRM& stiffness, const Eigen::VectorXd& lumped_mass, std::uint64_t seed);

/// @brief The diffusion half of a PreparedHeart (K, M, A, ρ; no ECG) for a node cloud of spacing
///        @p spacing_mm whose domain is @p inside, with @p config's meshfree settings and diffusion
///        coefficients as given (no calibration). @p operators_out receives the full EFG operators.
PreparedHeart prepare_diffusion(const Points& nodes, const Points& fibres, double spacing_mm,
                                const std::function<bool(const Eigen::Vector3d&)>& inside, const ForwardConfig& config,
                                MeshfreeOperators* operators_out = nullptr);

/// @brief Assembles the operators and the ECG transfer matrix of @p geometry; the calibration
///        slabs, when config.conductivity.calibrate is set, run on @p device.
PreparedHeart prepare_heart(const Geometry& geometry, const ForwardConfig& config, const Device& device);

/// @brief The stimulus schedule of @p config on @p heart (dimensionless times); InputError naming
///        the site when a site selects no node.
StimulusSchedule make_stimulus(const Heart& heart, const StimulusConfig& config, const AlievPanfilovParameters& model);

/// @brief The time step: time.dt_ms when set (InputError when above the stability limit
///        2/ρ(A)), else min(safety · 2/ρ, max_dt); then shortened so that it divides the sampling
///        interval. Dimensionless.
double choose_time_step(const PreparedHeart& prepared, const ForwardConfig& config);

/// @brief The ensemble problem for @p heart with its prepared operators.
SimulationProblem make_problem(const Heart& heart, const PreparedHeart& prepared, const ForwardConfig& config);

/// @brief The instants (ms) at which a run of @p problem records the ECG: every steps_per_sample
///        steps from t = 0, as synth stores them and a measurement must be sampled.
std::vector<double> recorded_times_ms(const SimulationProblem& problem);

}  // namespace cardiobo
