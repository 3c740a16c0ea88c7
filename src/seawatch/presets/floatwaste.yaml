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
