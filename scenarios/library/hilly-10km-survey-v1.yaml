id: hilly-10km-survey-v1
description: >
  Issue 16: hilly-10km-markers-v4's run (same pipeline, pig, drive, twin with weld shocks, vibration and the
  high band, IMU adis16465-like, seed) surveyed only at the launcher and the receiver (10 cm survey sigma),
  processed with the pipeline-aware observations: EKF + smoother, heading and z-gyro bias as consider states,
  noise from the IMU datasheet, the straight-joint constraint and the joint lengths, the surveyed launcher and
  receiver as a closure adjustment. The line's construction records, as an operator would give them: joints
  of 12 m (the spec's weld spacing) and no angular misalignment at the girth welds (the spec has no doglegs).
  Target (issue 16): 95th-percentile horizontal error <= 0.05 % of the length (5 m).
pipeline: hilly-10km-v1
pig: default
drive:
  profile: [[0.0, 2.0]]
  basis: s
  static_s: 10.0
  launch_accel_mps2: 0.5
  stops: [{at_s_m: 5000.0, duration_s: 20.0}]
twin:
  weld_response: 1
  vibration: 1
  sensor_rate_hz: 200.0
  imu_hf_rate_hz: 2000.0
seed: 1
sensors:
  imu: adis16465-like
  markers:
    arclengths_m: [1.5, 9998.0]
    survey_sigma_h_m: 0.1
    survey_sigma_v_m: 0.1
    detection_jitter_s: 0.02
estimator:
  filter: ekf
  smooth: true
  heading_consider: true
  marker_adjust: true
  use_straight_joint: true
  use_joint_length: true
  joint_length_m: 12.0
  auto_noise: true
  noise:
    joint_dogleg_rad: 0.0
