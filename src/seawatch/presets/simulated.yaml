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
