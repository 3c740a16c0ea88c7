# R/V Philos of the asv_perception paper (asv-perception-camera-lidar-radar.txt, section IV-A):
# three forward-facing FLIR Blackfly BFLY-PGE-13E4C-CS cameras (1280x1024, 12 fps) covering
# 140 degrees together, a Velodyne VLP-16, a Simrad Broadband 4G radar and an Ellipse-D INS.
# Each camera has a 50 degree horizontal field of view (fx = 640 / tan 25 deg = 1372.5 px) and
# they are yawed -45, 0 and +45 degrees: 45 + 45 + 50 = 140 degrees with 5 degrees of overlap.
version: 1
platform:
  name: philos
  description: Boston Whaler R/V Philos (MIT Sea Grant), Charles River
  paper: asv-perception-camera-lidar-radar
  length_m: 7.6
  beam_m: 2.6
origin:
  latitude_deg: 42.3570
  longitude_deg: -71.0870
sensors:
  - type: camera
    name: camera_left
    topic: /camera_left/image_raw/compressed
    frame_id: camera_left_optical
    rate_hz: 12
    width: 1280
    height: 1024
    fx: 1372.5
    fy: 1372.5
    cx: 640
    cy: 512
    mount: {x_m: 2.0, y_m: 0.2, z_m: 2.5, yaw_deg: 45}
  - type: camera
    name: camera_center
    topic: /camera_center/image_raw/compressed
    frame_id: camera_center_optical
    rate_hz: 12
    width: 1280
    height: 1024
    fx: 1372.5
    fy: 1372.5
    cx: 640
    cy: 512
    mount: {x_m: 2.1, y_m: 0.0, z_m: 2.5}
  - type: camera
    name: camera_right
    topic: /camera_right/image_raw/compressed
    frame_id: camera_right_optical
    rate_hz: 12
    width: 1280
    height: 1024
    fx: 1372.5
    fy: 1372.5
    cx: 640
    cy: 512
    mount: {x_m: 2.0, y_m: -0.2, z_m: 2.5, yaw_deg: -45}
  - type: lidar
    name: lidar
    topic: /velodyne_points
    frame_id: velodyne
    rate_hz: 10
    max_range_m: 100
    mount: {x_m: 1.5, y_m: 0.0, z_m: 2.8}
  - type: marine_radar
    name: radar
    topic: /radar/spokes
    frame_id: radar
    rate_hz: 0.4          # one sweep per revolution at 24 rpm
    rotation_rpm: 24
    spokes_per_revolution: 2048
    range_cells: 1024
    max_range_m: 1852
    horizontal_beamwidth_deg: 5.2
    mount: {x_m: 0.5, y_m: 0.0, z_m: 3.5}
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
    horizontal_noise_m: 0.05    # RTK
  - type: ais
    name: ais
    topic: /ais/nmea
    frame_id: ais_link
    rate_hz: 0.1
pipeline:
  reorder_tolerance_s: 0.2
