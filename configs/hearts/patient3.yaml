# patient3: a small, thin-walled, vertical heart in a slim torso. Keys as in patient1.yaml
# (docs/configuration.md).
name: patient3
seed: 3
heart:
  nodes: 1200
  jitter: 0.15
  base_height_mm: 12
  lv:
    endo_radius_mm: 22
    endo_half_length_mm: 58
    wall_mm: 8
    apex_wall_mm: 8
  rv:
    septal_offset_mm: 16
    centre_height_mm: 4
    endo_half_width_mm: 31
    endo_half_depth_mm: 24
    endo_half_length_mm: 48
    wall_mm: 3.5
  fibres:
    helix_endo_deg: 60
    helix_epi_deg: -60
  placement:
    centre_mm: [-18, 32, 70]
    apex_direction: [-0.4, 0.45, -0.8]
    roll_deg: 25
torso:
  half_width_mm: 150
  half_depth_front_mm: 95
  half_depth_back_mm: 80
  half_height_mm: 265
  squareness: 2.8
  height_exponent: 6
  subdivisions: 4
electrodes:
  anterior_rows: 7
  anterior_columns: 12
  posterior_rows: 3
  posterior_columns: 11
  band_bottom_mm: -140
  band_top_mm: 100
  precordial_height_mm: 5
