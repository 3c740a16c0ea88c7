# WAM-V platform of the vision-lidar paper (usv-vision-lidar-fusion-wamv.txt).
# Camera: Baumer VCXG-25M with the calibrated intrinsics of the paper's Table 1. The paper does
# not state the image size; 1280x1024 is assumed (it keeps the calibrated principal point inside
# the image). Table 2's distortion values are not legible in the text: zero distortion here.
# Lidar: Velodyne VLP-16, limited to 60 m and +-45 degrees as in the paper.
version: 1
platform:
  name: wamv
  description: WAM-V 16 ft catamaran, RobotX configuration (camera + VLP-16 + INS)
  paper: usv-vision-lidar-fusion-wamv
  length_m: 4.9
  beam_m: 2.4
origin:
  latitude_deg: 21.3099
  longitude_deg: -157.8890
sensors:
  - type: camera
    name: front
    topic: /camera/front/image_raw/compressed
    frame_id: camera_front_optical
    rate_hz: 15
    width: 1280
    height: 1024
    fx: 1289.193642
    fy: 1289.865271
    cx: 654.435167
    cy: 568.754916
    distortion: [0.0, 0.0, 0.0, 0.0, 0.0]
    mount: {x_m: 1.2, y_m: 0.0, z_m: 1.6, pitch_deg: 2.0}
  - type: lidar
    name: lidar
    topic: /velodyne_points
    frame_id: velodyne
    rate_hz: 10
    model: VLP-16
    channels: 16
    vertical_fov_min_deg: -15
    vertical_fov_max_deg: 15
    azimuth_resolution_deg: 0.2
    max_range_m: 60
    azimuth_limit_deg: 45
    range_noise_m: 0.03
    mount: {x_m: 1.0, y_m: 0.0, z_m: 1.9}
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
    horizontal_noise_m: 0.5
pipeline:
  reorder_tolerance_s: 0.1
tracking:
  # the lidar tracker of the closed-loop missions (seawatch mission ... --perception pipeline;
  # chosen on the gate and obstacle-field missions, docs/missions.md): a tight gate on the
  # lidar's 3 cm clusters and a short memory for the small buoys of a RobotX course
  tracker:
    delete_after_s: 3.0
    initial_speed_sigma_mps: 1.0
  lidar:
    position_sigma_m: 0.3
    cluster_radius_m: 1.5
    # the clusters' own covariance (a few cm) leaves out how their centroid moves as the view
    # of a buoy changes: without this the lidar tracks re-initiated every second (gate 1-5:
    # 57-101 fused ids for 6-9 objects; docs/tracking.md, "Simulated harbor and gate"; chosen
    # on gate seeds 4-5 with the fusion settings below, scored on 1-3)
    added_position_sigma_m: 1.0
  fusion:
    coast_s: 2.0
    handover: true
    # a camera track with a range sigma of at most 3 m starts an obstacle: the buoys outside
    # the lidar's 60 m and +-45 degrees (3 m and 5 m gave the same on gate seed 5)
    camera_start_max_range_sigma_m: 3.0
