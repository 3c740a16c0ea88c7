# The milliAmpere sensors for the existence (IPDA) tracker (`seawatch eval tracking --modes ipda`,
# `tracking.tracker.kind: ipda`). Detection probability and clutter density per range band and the
# measurement noise were ESTIMATED, without ground truth, on Autoferry scenarios 2, 3, 4, 13 by
# seawatch.tracking.estimation (procedure in docs/tracking.md; regenerate: see docs/tracking.md);
# the existence settings are the in-sample choice of the leave-one-scenario-out grid
# (seawatch.eval.tracking.LOSO_GRIDS["ipda"]). The held-out figures re-estimate everything per fold.
tracker:
  process_noise_mps2: 0.5
  confirm_hits: 3
  confirm_window: 5
  delete_after_misses: 5
  delete_after_s: 8.0
  max_position_sigma_m: 80.0
  kind: ipda
  existence: {birth_density: 1.0e-06, confirm_existence: 0.7}
lidar:
  measurement: position
  position_sigma_m: 2.41
  bearing_sigma_deg: 2.0
  cluster_radius_m: 12.0
  extent_radius_m: 30.0
  max_range_m: 150.0
  initial_range_m: 100.0
  initial_range_sigma_m: 50.0
  range_bands_m: [50.0, 100.0]
  detection_probability: [0.863, 0.812, 0.667]
  clutter_density: [1.26e-05, 1.01e-05, 5.22e-06]
  scan_clutter: false
marine_radar:
  measurement: position
  position_sigma_m: 5.14
  bearing_sigma_deg: 2.0
  cluster_radius_m: 15.0
  extent_radius_m: 0.0
  max_range_m: 250.0
  initial_range_m: 100.0
  initial_range_sigma_m: 50.0
  range_bands_m: [100.0, 200.0]
  detection_probability: [0.934, 0.963, 0.99]
  clutter_density: [9.92e-06, 3.65e-06, 3.54e-06]
  scan_clutter: false
camera:
  measurement: bearing
  position_sigma_m: 2.0
  bearing_sigma_deg: 1.55
  cluster_radius_m: 0.0
  extent_radius_m: 0.0
  max_range_m: 10000.0
  initial_range_m: 100.0
  initial_range_sigma_m: 80.0
  range_bands_m: [50.0, 100.0, 200.0]
  detection_probability: [0.99, 0.799, 0.99, 0.965]
  clutter_density: [0.567, 0.567, 0.567, 0.567]
  scan_clutter: true
sensors:
  ir:
    measurement: bearing
    position_sigma_m: 2.0
    bearing_sigma_deg: 2.65
    cluster_radius_m: 0.0
    extent_radius_m: 0.0
    max_range_m: 10000.0
    initial_range_m: 100.0
    initial_range_sigma_m: 80.0
    range_bands_m: [50.0, 100.0, 200.0]
    detection_probability: [0.716, 0.556, 0.837, 0.01]
    clutter_density: [0.215, 0.215, 0.215, 0.215]
    scan_clutter: true
fusion:
  merge_distance_m: 0.0
  max_track_misses: 1
  confirmation: evidence
  detection_probability: {lidar: 0.95, radar: 0.95, eo: 0.95, ir: 0.95}
  clutter_hit_probability: {lidar: 0.45, radar: 0.5, eo: 0.9, ir: 0.9}
  prior_existence_probability: 0.35
  report_probability: 0.5
