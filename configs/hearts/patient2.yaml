# patient2: a larger, thicker-walled (hypertrophic) heart lying more horizontally in a broad,
# deep torso. Keys as in patient1.yaml (docs/configuration.md).
name: patient2
seed: 2
heart:
  nodes: 2000
  jitter: 0.15
  base_height_mm: 18
  lv:
    endo_radius_mm: 27
    endo_half_length_mm: 70
    wall_mm: 13
    apex_wall_mm: 11
  rv:
    septal_offset_mm: 20
    centre_height_mm: 8
    endo_half_width_mm: 38
    endo_half_depth_mm: 31
    endo_half_length_mm: 58
    wall_mm: 5
  fibres:
    helix_endo_deg: 65
    helix_epi_deg: -55
  placement:
    centre_mm: [-30, 40, 50]
    apex_direction: [-0.7, 0.45, -0.55]
    roll_deg: 40
torso:
  half_width_mm: 185
  half_depth_front_mm: 125
  half_depth_back_mm: 100
  half_height_mm: 300
  squareness: 3.3
  height_exponent: 6
  subdivisions: 4
electrodes:
  anterior_rows: 7
  anterior_columns: 12
  posterior_rows: 3
  posterior_columns: 11
  band_bottom_mm: -160
  band_top_mm: 115
  precordial_height_mm: -5
