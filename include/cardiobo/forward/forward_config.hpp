#pragma once
/// @file forward/forward_config.hpp
/// @brief The typed configuration of the forward model (`cardiobo prepare`, `simulate`, `bench`):
///        meshfree discretisation, conductivities, Aliev–Panfilov constants, time stepping and the
///        stimulus protocol (configs/simulation.yaml; docs/simulation.md). Times in ms at the
///        interface, converted to the model's dimensionless time with ms_per_unit. Read from YAML
///        by io/forward_config.hpp.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cardiobo/forward/aliev_panfilov.hpp"

namespace cardiobo {

/// @brief Element-free Galerkin settings (docs/simulation.md).
struct MeshfreeConfig {
  double support_factor = 2.5;        ///< r_s = α h
  int quadrature_points = 2;          ///< Gauss points per axis per background cell
  double cell_factor = 1.0;           ///< background cell size = cell_factor · h
  double domain_radius_factor = 0.62; ///< a point belongs to the myocardium when a node lies within this · h
};

/// @brief Tissue conductivities: D for the diffusion term (mm²/ms), σ for the ECG source (S/m).
struct ConductivityConfig {
  double diffusion_longitudinal_mm2_per_ms = 2.4;  ///< ≈ 0.6 m/s along fibres (Nagumo estimate, docs/simulation.md)
  double diffusion_transverse_mm2_per_ms = 0.6;    ///< anisotropy d_l/d_t = 4
  double intracellular_longitudinal_S_per_m = 0.174;  ///< Clerc 1976
  double intracellular_transverse_S_per_m = 0.019;
  double torso_S_per_m = 0.22;
  /// @brief When true, `prepare` replaces the diffusion coefficients by those for which a slab of
  ///        the heart's spacing conducts at the target velocities (calibration.hpp).
  bool calibrate = true;
  double target_velocity_longitudinal_m_per_s = 0.6;
  double target_velocity_transverse_m_per_s = 0.3;  ///< √(d_l/d_t) = 2 in the continuum
};

/// @brief Time stepping (forward Euler).
struct TimeConfig {
  double duration_ms = 450.0;
  double dt_ms = 0.0;                  ///< 0: automatic (stability and accuracy limits)
  double safety = 0.5;                 ///< fraction of the explicit stability limit 2/ρ(A)
  double max_dt_ms = 0.032;            ///< accuracy limit of the reaction (docs/simulation.md)
  /// 1: forward Euler of the whole system, dt ≤ max_dt_ms; M > 1: the reaction in M sub-steps
  /// under the step's diffusion term, dt ≤ min(M · max_dt_ms, max_diffusion_dt_ms)
  /// (docs/simulation.md, "Time integration").
  long reaction_substeps = 4;
  double max_diffusion_dt_ms = 0.084;  ///< accuracy limit of the diffusion step with sub-steps
  double sample_interval_ms = 1.0;     ///< ECG sampling
  double snapshot_interval_ms = 0.0;   ///< u snapshots (0: none)
};

/// @brief One stimulus site: nodes of the given AHA segments (1–18) in the given layer, optionally
///        only those within radius_mm of the selection's centroid.
struct StimulusSite {
  std::vector<int> segments;
  std::string layer = "endo";   ///< endo (depth < 0.25), epi (depth > 0.75) or all
  double radius_mm = 0.0;       ///< 0: the whole selection
  double onset_ms = 0.0;
  std::vector<long> nodes;      ///< explicit node list instead of segments (0-based)
};

/// @brief The stimulus protocol.
struct StimulusConfig {
  double amplitude = 8.0;       ///< du/dt units (a weaker stimulus fails against the electrotonic load of a calibrated heart)
  double duration_ms = 2.0;
  std::vector<StimulusSite> sites;  ///< default: Durrer-like early activation (docs/simulation.md)
};

/// @brief Everything the forward model reads from a config.
struct ForwardConfig {
  std::uint64_t seed = 1;
  MeshfreeConfig meshfree;
  ConductivityConfig conductivity;
  AlievPanfilovParameters model;
  TimeConfig time;
  StimulusConfig stimulus;
};

/// @brief The default stimulus sites: LV mid-septal endocardium (segments 8, 9) at 0 ms, mid
///        anterior and inferior paraseptal endocardium (7, 10) at 5 ms, RV endocardium near its
///        centre at 10 ms.
std::vector<StimulusSite> default_stimulus_sites();

}  // namespace cardiobo
