id: bends-v1-3mps-v3
description: >
  v3: v2 with the high band on (twin.imu_hf_rate_hz 2000: the weld-crossing and vibration motion above
  the truth's 80 Hz band reaches the IMU model, so aliasing and saturation within a sample appear).
  v2 (issue 15): v1 with the weld-crossing shocks and the cup-wall vibration on.
  bends-v1 (every bend type, welds every 12 m, a 15 m low-friction zone at s = 255 m) at a constant
  3 m/s after a 10 s static segment; default pig. Must-show run of the twin (issue 3).
pipeline: bends-v1
pig: default
drive:
  profile: [[0.0, 3]]
  basis: s
  static_s: 10.0
  launch_accel_mps2: 0.5
twin:
  weld_response: 1
  vibration: 1
  sensor_rate_hz: 200.0
  imu_hf_rate_hz: 2000.0   # the weld / vibration motion above the truth's band up to 800 Hz (truth_hf.parquet)
  stuck_timeout_s: 5.0
seed: 1
sensors: {}
estimator: {}
