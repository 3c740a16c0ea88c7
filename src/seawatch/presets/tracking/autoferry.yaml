# Tracking of the milliAmpere ferry's sensors in the Autoferry data set
# (`seawatch eval tracking --autoferry`): lidar and radar are positions, EO and IR cameras
# bearings. One setting for every scenario; how each value was chosen is in docs/tracking.md
# (measurement noise from the data's residuals; fusion hit rates estimated without ground truth
# by seawatch.eval.tracking.track_hit_rates, camera rates set by hand).
# range_bands_m / detection_probability / clutter_density / scan_clutter are the existence
# (IPDA) tracker's sensor model, here only the generic start of its estimation; the estimated
# values are in autoferry_ipda.yaml (the GNN modes ignore them).
tracker:
  process_noise_mps2: 0.5
  confirm_hits: 3
  confirm_window: 5
  delete_after_misses: 5
  delete_after_s: 8.0
  max_position_sigma_m: 80.0
lidar:
  measurement: position
  position_sigma_m: 3.0
  cluster_radius_m: 12.0
  extent_radius_m: 30.0      # R/V Gunnerus is 31 m long: two lidar returns 18-29 m apart
  max_range_m: 150.0
  range_bands_m: [50.0, 100.0]
  detection_probability: [0.9, 0.9, 0.9]
  clutter_density: [1.0e-4, 1.0e-4, 1.0e-4]
marine_radar:
  measurement: position
  position_sigma_m: 6.0
  cluster_radius_m: 15.0
  max_range_m: 250.0
  range_bands_m: [100.0, 200.0]
  detection_probability: [0.9, 0.9, 0.9]
  clutter_density: [1.0e-4, 1.0e-4, 1.0e-4]
camera:                      # the EO cameras (a partial section keeps the camera defaults: set them)
  measurement: bearing
  bearing_sigma_deg: 2.0
  initial_range_m: 100.0
  initial_range_sigma_m: 80.0
  max_range_m: 10000.0
  range_bands_m: [50.0, 100.0, 200.0]
  detection_probability: [0.5, 0.5, 0.5, 0.5]
  clutter_density: [1.0, 1.0, 1.0, 1.0]
  scan_clutter: true
sensors:
  ir:
    measurement: bearing
    bearing_sigma_deg: 3.0
    initial_range_sigma_m: 80.0
    max_range_m: 10000.0
    range_bands_m: [50.0, 100.0, 200.0]
    detection_probability: [0.5, 0.5, 0.5, 0.5]
    clutter_density: [1.0, 1.0, 1.0, 1.0]
    scan_clutter: true
fusion:
  merge_distance_m: 0.0
  max_track_misses: 1
  confirmation: evidence
  detection_probability: {lidar: 0.95, radar: 0.95, eo: 0.95, ir: 0.95}
  clutter_hit_probability: {lidar: 0.45, radar: 0.50, eo: 0.90, ir: 0.90}
  prior_existence_probability: 0.35
  report_probability: 0.5
