# The simulated world's default platform: every sensor kind seawatch handles, at the rates of
# the papers' hardware. A 6 m survey boat with one 1280x720 camera at 15 Hz (70 degree HFOV,
# mild barrel distortion), a VLP-16 lidar at 10 Hz, a 24 rpm marine radar, a 77 GHz mmWave
# radar at 10 Hz, a 100 Hz IMU, a 10 Hz GNSS and an AIS receiver.
version: 1
platform:
  name: simulated
  description: seawatch simulated survey boat carrying every supported sensor
  paper: ""
  length_m: 6.0
  beam_m: 2.4
origin:
  latitude_deg: 63.4389029083
  longitude_deg: 10.39908278
sensors:
  - type: camera
    name: front
    topic: /camera/front/image_raw/compressed
    frame_id: camera_front_optical
    rate_hz: 15
    width: 1280
    height: 720
    fx: 914.0
    fy: 914.0
    cx: 640.0
    cy: 360.0
    distortion: [-0.05, 0.01, 0.0, 0.0, 0.0]
    mount: {x_m: 1.5, y_m: 0.0, z_m: 2.2, pitch_deg: 3.0}
  - type: lidar
    name: lidar
    topic: /lidar/points
    frame_id: velodyne
    rate_hz: 10
    max_range_m: 100
    mount: {x_m: 1.2, y_m: 0.0, z_m: 2.6}
  - type: marine_radar
    name: radar
    topic: /radar/spokes
    frame_id: radar
    rate_hz: 0.4
    rotation_rpm: 24
    spokes_per_revolution: 1024
    range_cells: 512
    max_range_m: 1500
    mount: {x_m: 0.5, y_m: 0.0, z_m: 3.2}
  - type: mmwave_radar
    name: mmwave
    topic: /mmwave/points
    frame_id: mmwave
    rate_hz: 10
    mount: {x_m: 2.8, y_m: 0.0, z_m: 0.8}
  - type: imu
    name: imu
    topic: /imu/data
    frame_id: imu_link
    rate_hz: 100
  - type: gnss
    name: gnss
    topic: /gnss/fix
    frame_id: gnss_link
    rate_hz: 10
  - type: ais
    name: ais
    topic: /ais/nmea
    frame_id: ais_link
    rate_hz: 0.5
tracking:
  # Fused-track continuity on the simulated harbor (issue 17; docs/tracking.md, "Simulated
  # harbor and gate"), chosen on harbor seeds 11-13 (the figures are scored on seeds 1-5).
  # Detector covariances leave out the view-dependent shift of a hull's visible part and the
  # pose error: a lidar cluster says 0.1 m, its centroid scatters 0.3-1 m (radar and mmWave:
  # about 1 m said, 1.5-2 m seen); without the allowance the lidar tracks fail their gates and
  # re-initiate every 0.7 s (251 lidar ids for 18 objects in 30 s).
  lidar:
    added_position_sigma_m: 1.0
  marine_radar:
    added_position_sigma_m: 1.5
  mmwave_radar:
    added_position_sigma_m: 1.5
  fusion:
    coast_s: 2.0          # an obstacle outlives its lost track 2 s: the successor keeps its id
    handover: true        # a re-initiated track takes over from the one that lost the target
    merge_distance_m: 4.0 # lidar and radar obstacles of one hull (the pier's pillars: 5 m apart)
