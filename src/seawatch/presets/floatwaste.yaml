# Floating-waste USV of the RISFNet paper (risfnet-camera-mmwave-radar-fusion.txt, section 4.1):
# one 1280x720 RGB camera at 15 Hz, an IMU at 10 Hz and a TI AWR1843 77 GHz FMCW radar at 10 Hz
# with 30 m maximum range, 0.04 m range resolution, 4.10 m/s maximum and 0.03 m/s velocity
# resolution. The camera's intrinsics are not given; a 70 degree horizontal field of view
# (fx = 640 / tan 35 deg = 914.0 px) is assumed.
version: 1
platform:
  name: floatwaste
  description: small inland-water cleaning USV with camera and mmWave radar
  paper: risfnet-camera-mmwave-radar-fusion
  length_m: 2.0
  beam_m: 1.0
origin:
  latitude_deg: 31.0260
  longitude_deg: 121.4350
sensors:
  - type: camera
    name: front
    topic: /camera/image_raw/compressed
    frame_id: camera_optical
    rate_hz: 15
    width: 1280
    height: 720
    fx: 914.0
    fy: 914.0
    cx: 640
    cy: 360
    mount: {x_m: 0.6, y_m: 0.0, z_m: 0.8, pitch_deg: 5.0}
  - type: mmwave_radar
    name: mmwave
    topic: /mmwave/points
    frame_id: mmwave
    rate_hz: 10
    max_range_m: 30
    range_resolution_m: 0.04
    velocity_resolution_mps: 0.03
    max_velocity_mps: 4.10
    # the AWR1843 chirp behind those figures (TDM-MIMO, 3 Tx x 4 Rx): slope 50 MHz/us,
    # 750 complex samples at 10 Msps (3.75 GHz sampled: 0.04 m, 30 m), chirp period
    # 79.13 us x 3 Tx (4.10 m/s), 273 loops (0.03 m/s); the signal-level path uses the first
    # 256 samples and 64 loops (0.117 m, 0.128 m/s), see docs/mmwave.md
    carrier_frequency_hz: 77.0e+9
    bandwidth_hz: 3.75e+9
    ramp_time_s: 75.0e-6
    idle_time_s: 4.13e-6
    adc_samples_per_chirp: 750
    sample_rate_hz: 10.0e+6
    chirps_per_frame: 273
    tx_azimuth_antennas: 2
    tx_elevation_antennas: 1
    rx_antennas: 4
    adc_path_samples_per_chirp: 256
    adc_path_chirps_per_frame: 64
    cfar_kind: ca
    cfar_guard_cells: [2, 1]
    cfar_training_cells: [6, 3]
    cfar_threshold_db: 6.0
    cfar_os_rank: 0.75
    mount: {x_m: 0.7, y_m: 0.0, z_m: 0.5}
  - type: imu
    name: imu
    topic: /imu/data
    frame_id: imu_link
    rate_hz: 10
  - type: gnss
    name: gnss
    topic: /gnss/fix
    frame_id: gnss_link
    rate_hz: 5
# Floating waste end to end (docs/tracking.md, "Floating waste"): a bottle gives at most one
# mmWave return per frame, in a third to nine tenths of the frames within 20 m; the chain takes
# single returns from the radar's 1 m blind zone on and drops the water clutter of the lower beam
# edge by its radar cross-section; the radar tracker confirms 3 hits in 8 scans and coasts 10;
# the camera's flat-water range (0.4-1.8 m sigma within 30 m) may start a fused obstacle.
processing:
  mmwave_radar:
    min_range_m: 1.0
    cluster_min_points: 1
    cluster_distance_m: 1.0
    min_rcs_m2: 0.001
    bearing_sigma_rad: 0.06
tracking:
  scoring_range_m: 30
  tracker:
    initial_speed_sigma_mps: 1.0
    process_noise_mps2: 0.2
  mmwave_radar:
    cluster_radius_m: 0.5
    confirm_hits: 3
    confirm_window: 8
    delete_after_misses: 10
  fusion:
    camera_start_max_range_sigma_m: 2.0
