# patient1: average adult heart, upright orientation, medium torso. Lengths mm, angles degrees,
# torso frame RAS (x to the patient's right, y anterior, z superior), origin at the torso centre.
# Every key is documented in docs/configuration.md; omitted keys take these values.
name: patient1
seed: 1
heart:
  nodes: 1500            # target node count (or spacing_mm: lattice spacing h, not both)
  jitter: 0.15           # lattice jitter, fraction of h
  base_height_mm: 15     # base plane above the LV spheroid centre
  lv:
    endo_radius_mm: 25
    endo_half_length_mm: 65
    wall_mm: 10
    apex_wall_mm: 10
  rv:
    septal_offset_mm: 18
    centre_height_mm: 5
    endo_half_width_mm: 35
    endo_half_depth_mm: 28
    endo_half_length_mm: 55
    wall_mm: 4
  fibres:
    helix_endo_deg: 60
    helix_epi_deg: -60
  placement:
    centre_mm: [-25, 35, 60]
    apex_direction: [-0.55, 0.5, -0.67]   # left, anterior, inferior
    roll_deg: 30                           # septum turned towards the front
torso:
  half_width_mm: 165
  half_depth_front_mm: 110
  half_depth_back_mm: 90
  half_height_mm: 280
  squareness: 3.0
  height_exponent: 6
  subdivisions: 4
electrodes:
  anterior_rows: 7
  anterior_columns: 12
  posterior_rows: 3
  posterior_columns: 11
  band_bottom_mm: -150
  band_top_mm: 110
  precordial_height_mm: 0
