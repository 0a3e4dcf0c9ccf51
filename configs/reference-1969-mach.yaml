# The reference vehicle with an ILLUSTRATIVE Mach table. The paper used Mach-dependent
# coefficients but did not publish them: these rows are made up to exercise Mach tables and
# the "criterion at max q" rule (at max q the vehicle is near Mach 12, where they equal the
# paper's hypersonic values). Everything else as configs/reference-1969.yaml.
name: reference-1969-mach
mass:
  mass_slug: 2.704929
  pitch_inertia_slug_ft2: 2.705263
  roll_inertia_slug_ft2: 0.3163414
  reference_length_ft: 4.751365
  reference_area_ft2: 0.9185228
aero:
  table:
    - {mach: 2.0,  ca: 0.150, cna_per_rad: 0.620, cma_per_rad: -0.0260, cmq_per_rad: -0.80}
    - {mach: 5.0,  ca: 0.132, cna_per_rad: 0.650, cma_per_rad: -0.0232, cmq_per_rad: -0.88}
    - {mach: 12.0, ca: 0.120, cna_per_rad: 0.670, cma_per_rad: -0.0208, cmq_per_rad: -0.95}
    - {mach: 20.0, ca: 0.114, cna_per_rad: 0.680, cma_per_rad: -0.0196, cmq_per_rad: -1.00}
entry:
  velocity_ft_s: 19500.0
  flight_path_angle_deg: -32.0
  altitude_ft: 400000.0
  roll_rate_rad_s: 12.56
  pitch_rate_rad_s: 0.0
  yaw_rate_rad_s: 0.07
  alpha_deg: 0.3
  beta_deg: 0.0
atmosphere: {model: exponential, sea_level_density_slug_ft3: 0.0023769, scale_height_ft: 23500.0}
earth: {model: flat, gravity_ft_s2: 32.174}
asymmetry: {cg_offset_y_ft: 0.0025, cg_offset_z_ft: 0.0, cm0: 0.0, cn0: 0.000260}
