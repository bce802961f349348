id: hilly-10km-markers-v4
description: >
  v4: v3 with the high band on (twin.imu_hf_rate_hz 2000: the weld-crossing and vibration motion above
  the truth's 80 Hz band reaches the IMU model, so aliasing and saturation within a sample appear).
  v3 (issue 15): v2 with the weld-crossing shocks (2 mm beads every 12 m) and the cup-wall vibration on.
  What operators specify, as a survey is run: hilly-10km-v1 with the industrial-grade MEMS IMU
  (ADIS16465-like), above-ground markers every 1 km plus the surveyed launcher and receiver
  (10 cm survey sigma), EKF + fixed-interval smoother with the filter noise from the sensor
  specification (scenarios/noise/adis16465-like-v1.yaml), acceleration-compensated pendulums.
  v1 had no fix after 9 km (its 10 km marker lies beyond where the pig stops, 9998.8 m) and used
  the default noise model. Target (issue 6): 95th-percentile horizontal error <= 0.05 % of the
  marker spacing (0.5 m at 1 km).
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
  imu_hf_rate_hz: 2000.0   # the weld / vibration motion above the truth's band up to 800 Hz (truth_hf.parquet)
seed: 1
sensors:
  imu: adis16465-like
  markers:
    arclengths_m: [1.5, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0, 8000.0, 9000.0, 9998.0]
    survey_sigma_h_m: 0.1
    survey_sigma_v_m: 0.1
    detection_jitter_s: 0.02
estimator:
  filter: ekf
  smooth: true
  noise_file: scenarios/noise/adis16465-like-v1.yaml
  initial:
    gyro_bias_radps: 1.7e-5          # 3.5 deg/h left after the 10 s static estimate (ARW / sqrt(10 s) + B)
    accel_bias_mps2: 0.0196          # turn-on 2 mg: levelling cannot tell it from tilt
