# Forward model: meshfree discretisation, conductivities, Aliev–Panfilov constants, time stepping
# and stimulus. Used by `cardiobo prepare`, `simulate` and `bench simulate`; every key is
# documented in docs/simulation.md, and omitted keys take these values.
seed: 1
meshfree:
  support_factor: 2.5        # support radius r_s = α h
  quadrature_points: 2       # Gauss points per axis per background cell
  cell_factor: 1.0           # background cell size / h
  domain_radius_factor: 0.62 # quadrature points within this · h of a node are in the myocardium
conductivity:
  calibrate: true            # prepare fits the two diffusion coefficients below to these velocities
  target_velocity_longitudinal_m_per_s: 0.6
  target_velocity_transverse_m_per_s: 0.3
  diffusion_longitudinal_mm2_per_ms: 2.4   # used as given when calibrate is false, else the first guess
  diffusion_transverse_mm2_per_ms: 0.6
  intracellular_longitudinal_S_per_m: 0.174
  intracellular_transverse_S_per_m: 0.019
  torso_S_per_m: 0.22
model:
  k: 8
  epsilon0: 0.002
  mu1: 0.2
  mu2: 0.3
  epsilon: variable          # variable (Aliev & Panfilov 1996) or constant
  epsilon_constant: 0.01
  ms_per_unit: 12.9
time:
  duration_ms: 450
  dt_ms: 0                   # 0: automatic
  safety: 0.5
  max_dt_ms: 0.032           # accuracy limit of the reaction's (sub-)step
  reaction_substeps: 4       # the reaction in 4 sub-steps under each step's diffusion term; 1: forward Euler
  max_diffusion_dt_ms: 0.084 # accuracy limit of the step with sub-steps (docs/simulation.md, "Time integration")
  sample_interval_ms: 1.0
  snapshot_interval_ms: 0
stimulus:
  amplitude: 8.0              # du/dt units: lifts an uncoupled cell by 1.24 in 2 ms; weaker stimuli fail against the load of the surrounding tissue
  duration_ms: 2.0
  sites:
    - {segments: [8, 9], layer: endo, onset_ms: 0}
    - {segments: [7, 10], layer: endo, onset_ms: 5}
    - {segments: [18], layer: endo, radius_mm: 15, onset_ms: 10}
